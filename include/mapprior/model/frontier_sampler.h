#pragma once
// The frontier-expansion sampler (DESIGN §4): a perpetual map along a route. Windows of
// window x window tokens step along the route; in each, the tokens already on the canvas stay
// and the unknown ones are sampled autoregressively, in the dihedral scan order that reads the
// known tokens first. The canvas is then decoded by the frozen prior in overlapping tiles.
//
//   FrontierSampler fs(prior, sampler);                // frozen VQ prior + token transformer
//   FrontierOptions opt;  opt.seed = 7;  opt.width = 64;
//   TokenCanvas canvas;
//   FrontierStats st = fs.sample(route, canvas, opt);  // every token in the strip is now known
//   LayoutRaster map = fs.decode(canvas, route, opt);  // 0/255 layers, nodata outside the strip
//
// Orientation: the prior's codes are not dihedral-equivariant (the code of a rotated patch is
// not the rotated code), so the transform acts on token GRID positions only: the window's codes
// keep their values and are read in one of 8 scan orders. The sampler is trained on the same
// thing (sampler_trainer.h): encoded windows (themselves randomly flipped/rotated in pixel
// space, which only adds realistic data) read in a random one of the 8 orders, with the order
// given to the model as its start token. So every order the sampler meets here was in training,
// and the decoder always sees codes in the canvas's own orientation.
#include <cstdint>
#include <functional>
#include <map>
#include <vector>

#include "mapprior/core/layout_raster.h"
#include "mapprior/core/route.h"
#include "mapprior/core/sketch.h"
#include "mapprior/model/route_guide.h"
#include "mapprior/model/sampling.h"
#include "mapprior/model/token_canvas.h"
#include "mapprior/model/transformer.h"
#include "mapprior/model/vq_autoencoder.h"

namespace mapprior {

// The 8 flips/rotations of an n x n grid. For transform d, cell (r, c) of the transformed grid
// holds cell dihedral_source(d, n, r, c) of the original. d = 0 is the identity, 1-3 rotations,
// 4 the transpose, 5-7 the other reflections.
std::pair<int, int> dihedral_source(int d, int n, int r, int c);
// perm[i] = original row-major index of transformed row-major index i.
std::vector<std::int64_t> dihedral_permutation(int d, int n);
// Pairs (i < j) in scan order with i unknown and j known: what a causal model cannot use.
long unknown_before_known(const std::vector<std::uint8_t>& known_in_scan_order);
// The transform with the fewest unknown-before-known pairs (ties: the smallest d). `known` is
// row-major n x n in the original orientation.
int best_dihedral(const std::vector<std::uint8_t>& known, int n, long* cost = nullptr);

struct FrontierOptions {
  double step = 32.0;         // metres between window centres along the route (32 m = 4 tokens)
  double width = 96.0;        // metres: tokens whose centre is within width / 2 of the route are sampled
  // Lanes: the route is cut into pieces of at least `segment` metres whose frontiers advance side
  // by side, one window of each per batched transformer pass; the gap left before each piece's
  // successor is then filled with both sides known (see sample()). 0 = one frontier.
  double segment = 0.0;
  int batch = 32;             // most windows in one transformer pass
  // Threads for sampling (restored afterwards); 0 = leave LibTorch's setting. One is fastest on
  // 2 cores: a batch-1 KV step is a chain of small gemv calls that a second thread only slows
  // (docs/benchmarks.md, Sampler).
  int sampling_threads = 1;
  // Route following, by the guides the sampler has (at least one is needed):
  // - the sketch model (set_sketch_model): every window's route is drawn as a corridor sketch
  //   (core/sketch.h) and each sampled token's logits get sketch_weight * log p_sketch(z | sketch);
  // - the code statistics (set_route_guide): tokens under the centre line keep only codes that are
  //   drivable there (route_guide.h, guide_strength).
  bool follow_route = false;
  double sketch_weight = 1.5;  // chosen on train windows (docs/realism.md, "Sketch following")
  // Sketch route following: procedural side streets (core/procedural_route.h side_streets),
  // drawn into the sketch only, on average this many metres apart along the route; 0 = none.
  // They run width / 2 + 16 m from the route, out of the strip.
  double side_streets = 80.0;
  // Width-coded sketch models (--preset sketch-widths; generate sets it from the model's card):
  // the route and each side street are drawn at a road width class (core/sketch.h), the route
  // in seeded stretches (core/procedural_route.h width_stretches) of classes drawn with the
  // train windows' shares (kRoadWidthShare), or all of it at `road_width` when that is >= 0.
  bool sketch_widths = false;
  int road_width = -1;        // -1 = drawn per stretch; 0 narrow, 1 medium, 2 wide
  // 0: keep only the codes drivable under the route (a hard mask); > 0: add this times
  // log(drivable fraction) to their logits instead, so a likely code that is less drivable
  // can still win.
  double guide_strength = 0.0;
  SamplingOptions sampling;   // temperature, top-k, top-p
  std::uint64_t seed = 1;     // the same seed, models and route give the same canvas
  // Decoding: drivable islands (8-connected components clear of the decoded tile's border,
  // core/islands.h) smaller than this are removed, with the paint on them; real maps have
  // almost none between 1 and 64 m². 0 keeps them.
  double min_island_m2 = 64.0;
  int tile = 16;              // decoding tile side in tokens
  int margin = 2;             // tokens decoded around each tile and discarded (no seams)
  void check() const;         // throws InputError naming the option
};

struct FrontierStats {
  long windows = 0;          // windows that sampled something
  long lanes = 1;            // frontiers advanced side by side (FrontierOptions::segment)
  long passes = 0;           // batched window passes
  long guided = 0;           // tokens sampled under the route with the route guide's mask
  long sketched = 0;         // tokens sampled with the sketch model's log-probabilities
  long side_streets = 0;     // procedural side streets drawn into the sketch
  // Route metres drawn at each road width class (FrontierOptions::sketch_widths; else all 0).
  std::vector<double> route_width_m;
  long cleanup_windows = 0;  // of which centred on strip tokens the route windows missed
  long sampled = 0;          // tokens sampled (strip and the context before them)
  long fed = 0;              // known tokens fed as context
  double seconds = 0;
};

// The strip: tokens whose centre lies within width / 2 of the route, in route order.
// The sampler samples the strip of sampled_strip_width(width, token size), a token's half
// diagonal wider on each side, so that every pixel within width / 2 of the route lies in a
// sampled token; the map is then cut to width / 2 per pixel.
struct TokenStrip {
  TokenCanvas mask{32};              // 1 inside the strip
  std::vector<TokenCoord> order;     // each strip token once, in the order the route reaches it
  std::vector<double> arc;           // arc length (m) at which the route reached order[i]
};
TokenStrip strip_tokens(const Route& route, double width, double token_size);
double sampled_strip_width(double width, double token_size);

// One decoded tile: the codes' layers for token rectangle [col0, col0 + cols) x [row0, row0 + rows),
// binary (0/255), kNumClasses planes of (rows * px) x (cols * px) pixels, row-major.
struct DecodedTile {
  std::int64_t col0 = 0, row0 = 0;
  int cols = 0, rows = 0, pixels_per_token = 0;
  std::vector<std::uint8_t> layers;
  long islands = 0;  // drivable islands removed (FrontierOptions::min_island_m2) touching the core
};

class FrontierSampler {
 public:
  // The sampler's vocabulary must equal the prior's codebook and its window the prior's latent
  // grid; throws ModelError otherwise. Both are used in eval mode without gradients.
  FrontierSampler(VQAutoencoder prior, TokenTransformer sampler);

  int window() const { return window_; }
  int pixels_per_token() const { return ppt_; }
  double token_size() const { return ppt_ * kMetersPerPixel; }  // metres

  // Samples every strip token of the route onto the canvas (known tokens are kept).
  FrontierStats sample(const Route& route, TokenCanvas& canvas, const FrontierOptions& opt);
  // Samples the unknown tokens of one window (origin col0, row0) that `need` marks (row-major,
  // original orientation), plus the unknown ones before them in the chosen scan order.
  // Returns the tokens sampled.
  long sample_window(TokenCanvas& canvas, std::int64_t col0, std::int64_t row0,
                     const std::vector<std::uint8_t>& need, const SamplingOptions& sampling,
                     torch::Generator& gen, long* fed = nullptr);

  // A window to sample: origin and the row-major need mask (original orientation).
  struct WindowJob {
    std::int64_t col0 = 0, row0 = 0;
    std::vector<std::uint8_t> need;
  };
  // Samples several windows in one batched pass (their token rectangles must not overlap: each
  // reads the canvas before any writes). Rows advance together; runs of positions known in every
  // row are fed at once. The same jobs and generator state give the same codes. Returns the
  // tokens sampled per job; `fed` adds the known tokens fed as context.
  std::vector<long> sample_windows(TokenCanvas& canvas, const std::vector<WindowJob>& jobs,
                                   const SamplingOptions& sampling, torch::Generator& gen,
                                   long* fed = nullptr);

  // Decodes the strip's tiles one at a time, in row-major tile order, and hands each to `sink`
  // (for streaming). Unknown tokens in a tile's margin take the prior's empty-map code.
  void decode_tiles(const TokenCanvas& canvas, const TokenStrip& strip, const FrontierOptions& opt,
                    const std::function<void(const DecodedTile&)>& sink);
  // The sampled strip's bounding rectangle as a raster (0.5 m pixels aligned to the token grid,
  // world origin at token (0, 0)'s north-west corner); pixels whose centre is more than
  // width / 2 from the route are nodata.
  LayoutRaster decode(const TokenCanvas& canvas, const Route& route, const FrontierOptions& opt);
  // The raster decode() fills, without allocating it: size and georeference. InputError when a
  // side is over 2^31 - 1 px.
  struct MapExtent {
    int width = 0, height = 0;
    GeoReference geo;
    TokenCoord lo, hi;  // token rectangle
  };
  MapExtent map_extent(const Route& route, const FrontierOptions& opt) const;
  // decode() a tile at a time, for maps too large for memory: each tile as a georeferenced
  // raster with the strip's nodata mask, and its pixel offset in map_extent()'s raster.
  // *islands (when given) gets the drivable islands removed (FrontierOptions::min_island_m2).
  void decode_to(const TokenCanvas& canvas, const Route& route, const FrontierOptions& opt,
                 const std::function<void(int x0, int y0, LayoutRaster& tile)>& sink,
                 long* islands = nullptr);
  std::int32_t empty_code() const { return empty_code_; }
  // The code statistics that route following uses (FrontierOptions::follow_route).
  void set_route_guide(RouteGuide guide) { guide_ = std::move(guide); }
  // The sketch model for route following (FrontierOptions::follow_route): a one-step refine
  // model trained with --preset sketch for this prior. ModelError when it is not one.
  void set_sketch_model(TokenTransformer model);
  bool has_sketch_model() const { return !sketch_.is_empty(); }
  bool has_route_guide() const { return !guide_.empty(); }
  // The sketch that route following gives the sketch model for the window whose top-left token
  // is (col0, row0): [1, 6, S, S], the route's corridor (SketchParams::corridor_m) in the
  // drivable plane, 0 elsewhere.
  // radius_m: the corridor's half width (a width class's kRoadWidthCorridor_m).
  torch::Tensor sketch_window(const Route& route, std::int64_t col0, std::int64_t row0,
                              double radius_m = SketchParams{}.corridor_m) const {
    return route_sketch(route_pieces({{route.points(), radius_m}}), col0, row0);
  }
  // Which sub-cells (route_guide.h) of each token the route's centre line crosses, by (col, row).
  using RouteCells = std::map<std::pair<std::int64_t, std::int64_t>, std::uint16_t>;
  RouteCells route_cells(const Route& route) const;

 private:
  VQAutoencoder prior_;
  TokenTransformer sampler_;
  int window_ = 0, ppt_ = 0;
  std::int32_t empty_code_ = 0;
  RouteGuide guide_;
  TokenTransformer sketch_{nullptr};

  // A line of the sketch (the route or a stretch of it, a side street) and its corridor's half
  // width; a piece of one.
  struct SketchLine {
    Polyline points;
    double radius_m = 4.0;
  };
  struct SketchPiece {
    Vec2 a, b;
    double radius_m = 4.0;
  };
  // Sketch lines cut into pieces of at most half a token, by the token of each piece's midpoint.
  using RoutePieces = std::map<std::pair<std::int64_t, std::int64_t>, std::vector<SketchPiece>>;
  RoutePieces route_pieces(const std::vector<SketchLine>& lines) const;
  // What route following draws into the sketch: the route (at its stretches' widths when
  // opt.sketch_widths) and the side streets; fills st's side_streets and route_width_m.
  std::vector<SketchLine> sketch_lines(const Route& route, const FrontierOptions& opt,
                                       FrontierStats* st) const;
  // The sketch of the route in window (col0, row0): [1, 6, S, S], corridors in the drivable plane.
  torch::Tensor route_sketch(const RoutePieces& pieces, std::int64_t col0, std::int64_t row0) const;

  // The sketch model's weighted log-probabilities [N, V] by window origin. A window not yet
  // known is computed in one batch with the route windows planned after it (a batch-1 pass of
  // the encoder and the one-step model costs about twice as much per window), and only the
  // newest entries are kept.
  struct SketchCache {
    using Key = std::pair<std::int64_t, std::int64_t>;
    std::vector<Key> planned;              // route window origins in sampling order
    std::map<Key, std::size_t> plan_index;  // first position of each in `planned`
    std::map<Key, torch::Tensor> logp;
    std::vector<Key> order;                // insertion order, for eviction
    int threads = 0;                       // for the sketch passes (0 = as set)
  };
  // Route following inside one sample(): the route's cells and pieces, the weights, and the
  // tokens guided.
  struct Guidance {
    const RouteCells* cells = nullptr;  // code statistics (null: not used)
    double strength = 0.0;
    long guided = 0;
    const RoutePieces* pieces = nullptr;  // sketch model (null: not used)
    double sketch_weight = 0.0;
    long sketched = 0;
    SketchCache sketch;
  };
  // The weighted sketch log-probabilities of these window origins: [B, N, V].
  torch::Tensor sketch_log_probs(Guidance& g, const std::vector<SketchCache::Key>& origins);
  std::vector<long> sample_windows(TokenCanvas& canvas, const std::vector<WindowJob>& jobs,
                                   const SamplingOptions& sampling, torch::Generator& gen,
                                   long* fed, Guidance* guidance);
};

}  // namespace mapprior
