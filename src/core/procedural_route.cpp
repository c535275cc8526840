#include "mapprior/core/procedural_route.h"

#include <cmath>
#include <random>
#include <sstream>

#include "mapprior/core/error.h"

namespace mapprior {

void CurvyRouteOptions::check() const {
  if (!(min_radius > 0)) throw InputError("curvy route: min_radius must be > 0 metres");
  if (!(min_wavelength > 0) || !(max_wavelength >= min_wavelength))
    throw InputError("curvy route: need 0 < min_wavelength <= max_wavelength");
  if (waves < 1) throw InputError("curvy route: waves must be >= 1");
  if (!(max_heading_deviation > 0)) throw InputError("curvy route: max_heading_deviation must be > 0");
  if (!(vertex_spacing > 0)) throw InputError("curvy route: vertex_spacing must be > 0");
}

static void check_length(double length) {
  if (!(length > 0) || !std::isfinite(length))
    throw InputError("--length must be > 0 (for example 30km or 500m), got " +
                     std::to_string(length) + " m");
}

Route straight_route(double length) {
  check_length(length);
  return Route({{0.0, 0.0}, {length, 0.0}}, "straight route");
}

Route curvy_route(double length, const CurvyRouteOptions& opt) {
  check_length(length);
  opt.check();
  std::mt19937_64 rng(opt.seed);
  auto uniform = [&rng] { return uniform01(rng); };
  const double pi = 3.14159265358979323846;
  std::vector<double> a(opt.waves), k(opt.waves), phi(opt.waves);
  double sum = 0;
  for (int i = 0; i < opt.waves; ++i) {
    double lam = opt.min_wavelength * std::pow(opt.max_wavelength / opt.min_wavelength, uniform());
    k[i] = 2 * pi / lam;
    phi[i] = 2 * pi * uniform();
    a[i] = 0.25 + uniform();
    sum += a[i];
  }
  // theta(s) = -sum_i a_i / k_i cos(k_i s + phi_i): its derivative is kappa, and the swing is
  // centred on east, so |theta| <= sum_i a_i / k_i.
  double swing = 0;
  for (int i = 0; i < opt.waves; ++i) swing += a[i] / k[i];
  const double scale = std::min(1.0 / (sum * opt.min_radius), opt.max_heading_deviation / swing);
  for (int i = 0; i < opt.waves; ++i) a[i] *= scale;
  auto heading = [&](double s) {
    double t = 0;
    for (int i = 0; i < opt.waves; ++i) t -= a[i] / k[i] * std::cos(k[i] * s + phi[i]);
    return t;
  };

  // Integrate position with Simpson's rule over each vertex interval (1 m sub-steps).
  Polyline pts{{0.0, 0.0}};
  Vec2 p(0.0, 0.0);
  const int n = static_cast<int>(std::ceil(length / opt.vertex_spacing));
  const int sub = std::max(1, static_cast<int>(std::ceil(opt.vertex_spacing)));
  for (int v = 0; v < n; ++v) {
    double s0 = v * opt.vertex_spacing, s1 = std::min(length, s0 + opt.vertex_spacing);
    double h = (s1 - s0) / sub;
    for (int j = 0; j < sub; ++j) {
      double a0 = s0 + j * h, am = a0 + h / 2, a1 = a0 + h;
      double c = (std::cos(heading(a0)) + 4 * std::cos(heading(am)) + std::cos(heading(a1))) / 6;
      double s = (std::sin(heading(a0)) + 4 * std::sin(heading(am)) + std::sin(heading(a1))) / 6;
      p += Vec2(c, s) * h;
    }
    pts.push_back(p);
  }
  return Route(pts, "curvy route");
}

double parse_length(const std::string& text) {
  std::istringstream in(text);
  double v = 0;
  std::string unit;
  if (!(in >> v)) throw InputError("--length '" + text + "': expected a number with km or m, like 30km");
  in >> unit;
  std::string rest;
  if (in >> rest) throw InputError("--length '" + text + "': unexpected '" + rest + "'");
  double scale = 0;
  if (unit.empty() || unit == "m") scale = 1;
  else if (unit == "km") scale = 1000;
  else throw InputError("--length '" + text + "': unknown unit '" + unit + "'; use m or km");
  if (!(v > 0) || !std::isfinite(v))
    throw InputError("--length '" + text + "': the length must be > 0");
  if (v * scale > kMaxRouteLength)
    throw InputError("--length '" + text + "': more than the limit of " +
                     std::to_string(static_cast<long>(kMaxRouteLength / 1000)) +
                     " km (days of sampling on a CPU); generate it in pieces");
  return v * scale;
}

}  // namespace mapprior

namespace mapprior {

std::vector<Polyline> side_streets(const Route& route, double spacing, double length,
                                   std::uint64_t seed) {
  if (!(spacing > 0)) throw InputError("--side-streets must be > 0 metres (or 0 for none)");
  if (!(length > 0)) throw InputError("side streets: length must be > 0 metres");
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 17);  // not the route's own stream
  auto uniform = [&rng] { return uniform01(rng); };
  constexpr double kMaxTurn = 25.0 * 3.14159265358979323846 / 180.0;
  std::vector<Polyline> out;
  const double L = route.length();
  // Gaps: spacing / 3 plus an exponential of mean 2 spacing / 3, so the mean gap is `spacing`.
  auto gap = [&] { return spacing / 3 - (2 * spacing / 3) * std::log(1 - uniform()); };
  for (double s = length + gap(); s < L - length; s += gap()) {
    const Vec2 p = route.point_at(s), t = route.tangent_at(s);
    const Vec2 left(-t.y(), t.x());
    const double kind = uniform();
    for (int side : {1, -1}) {
      if ((side == 1 && kind >= 2.0 / 3) || (side == -1 && kind < 1.0 / 3)) continue;
      const double turn = (2 * uniform() - 1) * kMaxTurn;
      const Vec2 n = side * left;
      const Vec2 dir = n * std::cos(turn) + t * std::sin(turn);
      out.push_back({p, p + dir * length});
    }
  }
  return out;
}

int draw_width_class(const std::vector<double>& shares, double u) {
  double total = 0;
  for (double w : shares) {
    if (!(w >= 0)) throw InputError("road width shares must be >= 0");
    total += w;
  }
  if (!(total > 0)) throw InputError("road width shares must not all be 0");
  double acc = 0;
  for (std::size_t k = 0; k < shares.size(); ++k) {
    acc += shares[k] / total;
    if (u < acc) return static_cast<int>(k);
  }
  return static_cast<int>(shares.size()) - 1;  // rounding at u near 1
}

std::vector<WidthStretch> width_stretches(const Route& route, const std::vector<double>& shares,
                                          std::uint64_t seed, int fixed) {
  std::mt19937_64 rng(seed * 0xD1B54A32D192ED03ull + 29);  // not the route's or side streets'
  auto uniform = [&rng] { return uniform01(rng); };
  std::vector<WidthStretch> out;
  const double L = route.length();
  if (fixed >= 0) return {{0.0, L, fixed}};
  for (double s = 0; s < L;) {
    const double e = std::min(L, s + 400 + 1200 * uniform());
    out.push_back({s, e, draw_width_class(shares, uniform())});
    s = e;
  }
  return out;
}

}  // namespace mapprior
