// read_map() / detect_format(): format dispatch, OpenStreetMap through netconvert, bad paths.
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "mapprior/core/error.h"
#include "mapprior/data/map_source.h"
#include "mapprior/data/netconvert.h"
#include "mapprior_test/test_paths.h"

namespace mapprior {
namespace {

using mapprior_test::kFixtures;
using mapprior_test::TempDir;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no Error)";
}

// A T-junction of two residential streets in Berlin (about 200 m each).
void write_tiny_osm(const fs::path& path) {
  std::ofstream(path) << R"(<?xml version="1.0" encoding="UTF-8"?>
<osm version="0.6" generator="hand">
  <bounds minlat="52.4500" minlon="13.4900" maxlat="52.4530" maxlon="13.4960"/>
  <node id="1" lat="52.4510" lon="13.4900" version="1"/>
  <node id="2" lat="52.4510" lon="13.4930" version="1"/>
  <node id="3" lat="52.4510" lon="13.4960" version="1"/>
  <node id="4" lat="52.4528" lon="13.4930" version="1"/>
  <way id="10" version="1">
    <nd ref="1"/><nd ref="2"/><nd ref="3"/>
    <tag k="highway" v="residential"/><tag k="name" v="Teststrasse"/>
  </way>
  <way id="11" version="1">
    <nd ref="2"/><nd ref="4"/>
    <tag k="highway" v="residential"/>
  </way>
</osm>
)";
}

TEST(DetectFormat, ByExtensionAndRootElement) {
  EXPECT_EQ(detect_format("a/osm.net.xml"), MapFormat::kSumoNet);
  EXPECT_EQ(detect_format("CITY.NET.XML"), MapFormat::kSumoNet);
  EXPECT_EQ(detect_format("x.osm"), MapFormat::kOsm);
  EXPECT_EQ(detect_format("x.osm.xml"), MapFormat::kOsm);
  EXPECT_EQ(detect_format("boston-seaport.json"), MapFormat::kNuScenes);
  EXPECT_EQ(detect_format("map.tif"), MapFormat::kGeoTiff);
  EXPECT_EQ(detect_format("map.tiff"), MapFormat::kGeoTiff);
  EXPECT_EQ(detect_format("notes.txt"), MapFormat::kUnknown);
  TempDir tmp;
  std::ofstream(tmp / "plain.xml") << "<?xml version=\"1.0\"?>\n<!-- netconvert <osm> config -->\n"
                                      "<net version=\"1.9\"></net>\n";
  EXPECT_EQ(detect_format(tmp / "plain.xml"), MapFormat::kSumoNet);
  std::ofstream(tmp / "o.xml") << "<?xml version=\"1.0\"?>\n<osm version=\"0.6\"></osm>\n";
  EXPECT_EQ(detect_format(tmp / "o.xml"), MapFormat::kOsm);
}

TEST(ReadMap, SumoNetMatchesTheDirectReader) {
  LayoutRaster r = read_map(kFixtures / "tiny_crossing.net.xml");
  EXPECT_EQ(r.width(), 452);
  EXPECT_EQ(r.height(), 293);
  EXPECT_EQ(r.metadata.at("source_format"), "sumo_net");
  EXPECT_GT(r.class_fraction(0), 0.02);
}

TEST(ReadMap, MissingPathNamesTheFile) {
  std::string msg = error_of([] { read_map(kFixtures / "nowhere.net.xml"); });
  EXPECT_NE(msg.find("nowhere.net.xml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("no such file"), std::string::npos) << msg;
}

TEST(ReadMap, UnknownFormatSaysWhatIsSupported) {
  TempDir tmp;
  std::ofstream(tmp / "roads.shp") << "x";
  std::string msg = error_of([&] { read_map(tmp / "roads.shp"); });
  EXPECT_NE(msg.find("roads.shp"), std::string::npos) << msg;
  EXPECT_NE(msg.find("unknown map format"), std::string::npos) << msg;
  EXPECT_NE(msg.find(".net.xml"), std::string::npos) << msg;
}

TEST(ReadMap, OpenStreetMapThroughNetconvert) {
  if (find_netconvert().empty()) GTEST_SKIP() << "netconvert not installed";
  TempDir tmp;
  write_tiny_osm(tmp / "tee.osm");
  LayoutRaster r = read_map(tmp / "tee.osm");
  EXPECT_EQ(r.metadata.at("source_format"), "osm");
  EXPECT_NE(r.geo.crs.find("+proj=utm"), std::string::npos) << r.geo.crs;
  // About 400 m of two-lane street on a ~420 x 220 m canvas.
  EXPECT_GT(r.class_fraction(0), 0.02);
  EXPECT_GT(r.class_fraction(2), 0.005);  // --sidewalks.guess added sidewalks
  EXPECT_GT(r.width() * r.geo.resolution, 380);
  EXPECT_LT(r.width() * r.geo.resolution, 480);
  // Only the input is in the directory afterwards: netconvert wrote to its own temp dir.
  int files = 0;
  for (const auto& e : fs::directory_iterator(tmp.path)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST(ReadMap, MalformedOsmNamesTheFile) {
  if (find_netconvert().empty()) GTEST_SKIP() << "netconvert not installed";
  TempDir tmp;
  std::ofstream(tmp / "broken.osm") << "<osm version=\"0.6\"><node id=\"1\" lat=\"52\"";
  std::string msg = error_of([&] { read_map(tmp / "broken.osm"); });
  EXPECT_NE(msg.find("broken.osm"), std::string::npos) << msg;
  EXPECT_NE(msg.find("netconvert"), std::string::npos) << msg;
}

TEST(RenderOptions, CheckRejectsBadValues) {
  RenderOptions o;
  EXPECT_NO_THROW(o.check());
  o.read.resolution = 0;
  EXPECT_THROW(o.check(), InputError);
  o = {};
  o.max_side = 4;
  EXPECT_THROW(o.check(), InputError);
}

}  // namespace
}  // namespace mapprior
