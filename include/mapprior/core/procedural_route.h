#pragma once
// Procedural routes for `mapprior generate`: a straight line east, or a smooth random curve from
// a seed. Both start at (0, 0) in the local metric frame.
//
//   Route r = straight_route(500.0);                    // (0, 0) -> (500, 0)
//   CurvyRouteOptions opt;  opt.seed = 7;
//   Route c = curvy_route(30000.0, opt);                // 30 km, same seed -> same route
#include <cstdint>
#include <random>
#include <vector>

#include "mapprior/core/route.h"

namespace mapprior {

// A uniform double in [0, 1) from the top 53 bits of one draw. std::mt19937_64 is specified bit
// exactly but the standard distributions are not, so every seeded draw here goes through this.
inline double uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

struct CurvyRouteOptions {
  std::uint64_t seed = 1;
  double min_radius = 60.0;     // metres: |curvature| <= 1 / min_radius everywhere
  double min_wavelength = 250;  // metres: shortest period of the curvature's sinusoids
  double max_wavelength = 1200; // metres: longest period
  int waves = 4;                // sinusoids summed
  // radians: the heading stays within this of east, so the route runs east overall and its
  // bounding box (what the map raster covers) stays a strip, not a square
  double max_heading_deviation = 1.2;
  double vertex_spacing = 4.0;  // metres between output vertices
  void check() const;           // throws InputError
};

// Throws InputError unless length > 0.
Route straight_route(double length);
// Curvature kappa(s) = sum_i a_i sin(2 pi s / lambda_i + phi_i) with random wavelengths, phases
// and weights from the seed, scaled so sum_i |a_i| <= 1 / min_radius and the heading, its
// integral (closed form, so vertices do not accumulate error), stays within
// max_heading_deviation of east. Throws InputError unless length > 0.
Route curvy_route(double length, const CurvyRouteOptions& options = {});

// Procedural side streets for route following (generate --side-streets): branches that leave
// the route at random arc lengths, on average `spacing` metres apart (at least spacing / 3),
// each to the left, to the right or both ways (a crossroads), at up to 25 degrees from the
// perpendicular, `length` metres long. None within `length` of either end. Each polyline starts
// on the route. The same route, spacing, length and seed give the same streets.
// Throws InputError unless spacing > 0 and length > 0.
std::vector<Polyline> side_streets(const Route& route, double spacing, double length,
                                   std::uint64_t seed);

// Road width classes (core/sketch.h) along a route, for width-coded sketches: stretches of 400 to
// 1 600 m (roads change class at junctions, not every block), each of a class drawn with
// probabilities `shares` (kRoadWidthClasses of them, summing to 1). A class >= 0 in `fixed`
// gives the whole route that class. Covers [0, route.length()] in order; seeded, a stream of
// its own. Throws InputError for shares that are negative or sum to 0.
struct WidthStretch {
  double s0 = 0, s1 = 0;  // arc lengths
  int width_class = 0;
};
std::vector<WidthStretch> width_stretches(const Route& route, const std::vector<double>& shares,
                                          std::uint64_t seed, int fixed = -1);
// A class drawn with probabilities `shares` from u in [0, 1).
int draw_width_class(const std::vector<double>& shares, double u);

// The longest route generate takes, in metres: beyond it even a narrow strip's raster would not
// fit in memory (and a curvy route's vertices alone would take gigabytes).
constexpr double kMaxRouteLength = 10'000'000.0;

// Parses a length with an optional unit: "30km", "500m", "1.5 km", "800" (metres).
// Throws InputError for anything else, a value <= 0 or one over kMaxRouteLength.
double parse_length(const std::string& text);

}  // namespace mapprior
