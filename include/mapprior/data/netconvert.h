#pragma once
// Runs SUMO's netconvert (Debian package `sumo`) to turn OpenStreetMap files into SUMO nets and
// to rebuild nets with guessed sidewalks and crossings. Outputs go to a private temp directory.
//
//   NetconvertResult r = netconvert_osm("city.osm");          // r.net_path: the converted net
//   LayoutRaster m = read_sumo_net(r.net_path);
//   NetconvertResult s = netconvert_rebuild_sidewalks("acosta.net.xml");
//   // r and s remove their temp directories when they go out of scope
#include <filesystem>
#include <string>

namespace mapprior {

namespace fs = std::filesystem;

// A converted net in a temporary directory that lives as long as this object.
class NetconvertResult {
 public:
  NetconvertResult() = default;
  explicit NetconvertResult(fs::path dir);
  NetconvertResult(NetconvertResult&& other) noexcept;
  NetconvertResult& operator=(NetconvertResult&& other) noexcept;
  NetconvertResult(const NetconvertResult&) = delete;
  NetconvertResult& operator=(const NetconvertResult&) = delete;
  ~NetconvertResult();

  fs::path dir;       // the temporary directory (removed by the destructor)
  fs::path net_path;  // dir / "net.net.xml"
};

// Path of the netconvert executable ($SUMO_HOME/bin, then PATH), or empty when not installed.
fs::path find_netconvert();

// netconvert --osm-files F --sidewalks.guess --crossings.guess, with SUMO_HOME defaulting to
// /usr/share/sumo. Throws InputError when netconvert is missing or fails (with its last message).
NetconvertResult netconvert_osm(const fs::path& osm_file);

// netconvert -s IN --sidewalks.guess --crossings.guess. The input is never modified.
NetconvertResult netconvert_rebuild_sidewalks(const fs::path& net_file);

}  // namespace mapprior
