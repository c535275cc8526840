#pragma once
// The metrics of DESIGN §7: IoU, linear and RBF MMD, ECE, and layout statistics.
// All accumulators stream: add() one window (or a whole raster) at a time, then result().
//
//   IoUAccumulator iou;  EceAccumulator ece;  LinearMmd mmd(6 * 192 * 192);
//   for (...) { iou.add(prob, gt, 192, 192); ece.add(prob, gt, 192, 192); mmd.add_real(gt); }
//   IoUResult r = iou.result();        // r.classes[c].iou, r.miou (nullopt: no class present)
//   LayoutStats s = layout_stats(raster);   // s.junctions_per_km(), s.seam_score() ...
//   nlohmann::json j = to_json(r);
//
// Conventions shared by every metric:
// - Arrays are plane-major: classes x height x width, row-major planes.
// - float inputs are probabilities in [0, 1]; uint8 inputs of ground truth are binary (nonzero =
//   on); uint8 probability inputs (LayoutRaster) are p * 255.
// - Pixels where a valid mask is 0 are left out of every count.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "mapprior/core/classes.h"
#include "mapprior/core/layout_raster.h"
#include "mapprior/core/skeleton.h"

namespace mapprior {

// ---------------------------------------------------------------------------------------------
// IoU

// The paper's threshold sweep {0.30, 0.35, ..., 0.70}; index 4 is 0.5. A pixel is predicted
// on at threshold t when p >= t (as BEVFusion's evaluation does).
inline constexpr int kNumIoUThresholds = 9;
inline constexpr int kIoUThreshold050 = 4;
inline double iou_threshold(int i) { return (30 + 5 * i) / 100.0; }

struct ClassIoU {
  bool present = false;            // the ground truth has at least one on pixel of this class
  std::uint64_t gt_pixels = 0;     // on pixels in the ground truth (valid pixels only)
  std::array<std::uint64_t, kNumIoUThresholds> intersection{};
  std::array<std::uint64_t, kNumIoUThresholds> union_{};
  double iou = 0;                  // at threshold 0.5; meaningful only when present
  double best_iou = 0;             // max over the 9 thresholds (lowest threshold wins ties)
  double best_threshold = 0.5;
  double iou_at(int i) const;      // Σ intersection / Σ union at threshold i (0 when union is 0)
};

struct IoUResult {
  std::vector<ClassIoU> classes;
  std::optional<double> miou;       // mean IoU@0.5 over present classes; nullopt if none present
  std::optional<double> miou_best;  // mean of per-class best-threshold IoU over present classes
};

// Dataset-level IoU: Σ intersection / Σ union over every window added, per class.
class IoUAccumulator {
 public:
  explicit IoUAccumulator(int classes = kNumClasses);
  // pred: probabilities, gt: nonzero = on, valid: height*width (nonzero = counted) or null.
  void add(const float* pred, const std::uint8_t* gt, int height, int width,
           const std::uint8_t* valid = nullptr);
  // pred values are p * 255 (a 0/255 map is a hard prediction), gt is binary (nonzero = on).
  void add_u8(const std::uint8_t* pred, const std::uint8_t* gt, int height, int width,
              const std::uint8_t* valid = nullptr);
  // gt: on where >= 128. Pixels invalid in either raster are left out. Sizes must match.
  void add(const LayoutRaster& pred, const LayoutRaster& gt);
  void merge(const IoUAccumulator& other);
  IoUResult result() const;
  int classes() const { return classes_; }

 private:
  void count(int c, int k, bool gt_on);
  int classes_;
  // Per class, a histogram over k = how many thresholds the prediction reaches (0..9), split by
  // ground truth: intersection(t_i) = Σ_{k>i} pos[k], union(t_i) = Σ pos + Σ_{k>i} neg[k].
  std::vector<std::array<std::uint64_t, kNumIoUThresholds + 1>> pos_, neg_;
};

// ---------------------------------------------------------------------------------------------
// MMD

// The paper's MMD: linear kernel on binarised, flattened maps, ‖mean(X) − mean(Y)‖², no scaling.
// X = real (ground-truth) windows, Y = generated (predicted) windows. Streams: keeps per-dimension
// on-counts only. Binarisation: float p >= 0.5; uint8 nonzero (binary 0/1 or 0/255 input).
class LinearMmd {
 public:
  explicit LinearMmd(std::size_t dims);
  void add_real(const std::uint8_t* window);
  void add_real(const float* window);
  void add_generated(const std::uint8_t* window);
  void add_generated(const float* window);
  // Adds the real windows of `other` (same dims), e.g. one real set shared by several generated.
  void add_real_of(const LinearMmd& other);
  // Throws InputError when either set is empty.
  double value() const;
  // Unbiased estimate of ‖E[X] − E[Y]‖² (the linear-kernel MMD² U-statistic):
  //   (‖Sx‖² − Σ Sx) / (n(n−1)) + (‖Sy‖² − Σ Sy) / (m(m−1)) − 2 Sx·Sy / (nm),
  // S = per-dimension on-counts (binary values, so Σ_i ‖x_i‖² = Σ Sx). Per dimension this is
  // value()'s (x̄ − ȳ)² less x̄(1 − x̄)/(n − 1) and ȳ(1 − ȳ)/(m − 1): value() grows by about
  // Σ p(1 − p) / n when a set is small, this does not. Can be slightly negative.
  // Throws InputError when a set has fewer than 2 windows.
  double value_unbiased() const;
  std::uint64_t real_count() const { return n_x_; }
  std::uint64_t generated_count() const { return n_y_; }
  std::size_t dims() const { return dims_; }

 private:
  std::size_t dims_;
  std::vector<std::uint32_t> sum_x_, sum_y_;
  std::uint64_t n_x_ = 0, n_y_ = 0;
};

struct RbfMmdOptions {
  int pool = 4;              // average-pooling factor (192 -> 48); H and W must divide by it
  int max_windows = 2000;    // per set; more are reservoir-subsampled with `seed` (0 = keep all)
  std::uint64_t seed = 1;    // reservoir sampling seed
  double sigma2 = 0;         // kernel bandwidth σ²; 0 = median heuristic (see rbf_mmd)
  void check() const;
};

struct RbfMmdResult {
  double mmd2 = 0;           // unbiased U-statistic of MMD² (can be slightly negative)
  double sigma2 = 0;         // bandwidth used
  double median_sq_dist = 0; // median pairwise squared distance of the pooled set
  std::size_t n_real = 0, n_generated = 0;
};

// MMD² with the Gaussian kernel k(a, b) = exp(-‖a − b‖² / (2σ²)), unbiased U-statistic:
//   MMD²_u = Σ_{i≠j} k(x_i,x_j)/(n(n−1)) + Σ_{i≠j} k(y_i,y_j)/(m(m−1)) − 2 Σ_{i,j} k(x_i,y_j)/(nm).
// Columns are samples (dims x n and dims x m), n, m >= 2. sigma2 <= 0 selects the median
// heuristic: σ² = median of ‖z_i − z_j‖² over all pairs i < j of the pooled set Z = X ∪ Y (mean of
// the two middle values for an even count); if that median is 0, the mean of the non-zero
// squared distances; if all are 0, σ² = 1 (then MMD² = 0).
//
// Groups (optional): y_groups[j] in [0, G) or -1 assigns generated sample j to a group (a stretch
// of route, say), and group_results gets, per group g, the MMD² of X against the samples of g
// alone, with the same σ² and from the same kernel matrix (nullopt when g has < 2 samples).
RbfMmdResult rbf_mmd(const Eigen::MatrixXf& x, const Eigen::MatrixXf& y, double sigma2 = 0,
                     const std::vector<int>* y_groups = nullptr,
                     std::vector<std::optional<RbfMmdResult>>* group_results = nullptr);

// Streams windows into rbf_mmd(): each window is binarised (as LinearMmd), then average-pooled by
// options.pool per class plane (a 6x192x192 window becomes a 6x48x48 = 13824-vector in [0, 1]).
class RbfMmd {
 public:
  RbfMmd(int classes, int height, int width, RbfMmdOptions options = {});
  void add_real(const std::uint8_t* window);
  void add_real(const float* window);
  // group: see rbf_mmd(); -1 = no group.
  void add_generated(const std::uint8_t* window, int group = -1);
  void add_generated(const float* window, int group = -1);
  // Throws InputError when a set has fewer than 2 windows. groups: per-group results (rbf_mmd()),
  // one entry per group id up to the largest one added.
  RbfMmdResult result(std::vector<std::optional<RbfMmdResult>>* groups = nullptr) const;
  std::size_t pooled_dims() const { return dims_; }

 private:
  struct Set {
    std::vector<std::vector<float>> kept;
    std::vector<int> group;  // per kept window
    std::uint64_t seen = 0;
  };
  template <typename T>
  void add(Set& set, const T* window, int group);
  int classes_, height_, width_;
  RbfMmdOptions options_;
  std::size_t dims_;
  std::uint64_t rng_state_;
  Set real_, generated_;
};

// ---------------------------------------------------------------------------------------------
// ECE

struct EceBin {
  std::uint64_t n = 0;
  double sum_p = 0;       // Σ p (confidence = sum_p / n)
  std::uint64_t on = 0;   // ground-truth positives (accuracy = on / n)
};

struct EceResult {
  std::optional<double> ece;       // over (pixel, class) samples of the present classes
  std::optional<double> ece_all;   // over every class, absent ones included
  std::vector<std::optional<double>> class_ece;  // per class; nullopt when the class has no samples
  std::vector<bool> present;       // ground truth has an on pixel of the class
  std::vector<EceBin> bins;        // pooled bins of the present classes
};

// Expected calibration error: every (valid pixel, class) pair is one sample with confidence p
// (for MapPrior, the mean of K samples) and label y in {0, 1}. Bins are equal-width on [0, 1]:
// b = min(floor(p * bins), bins − 1). ECE = Σ_b n_b |acc_b − conf_b| / n with acc_b = mean y and
// conf_b = mean p in bin b (the reliability-diagram form, on p itself, not max(p, 1 − p)).
class EceAccumulator {
 public:
  explicit EceAccumulator(int classes = kNumClasses, int bins = 15);
  void add(const float* prob, const std::uint8_t* gt, int height, int width,
           const std::uint8_t* valid = nullptr);
  void add_u8(const std::uint8_t* prob, const std::uint8_t* gt, int height, int width,
              const std::uint8_t* valid = nullptr);  // prob = p * 255
  EceResult result() const;

 private:
  int classes_, bins_;
  std::vector<std::vector<EceBin>> hist_;  // [class][bin]
};

// ---------------------------------------------------------------------------------------------
// AUROC

// Area under the ROC curve of a score as a predictor of a binary label (for refine: per-pixel
// uncertainty predicting where the mean map is wrong). Scores are histogrammed on [lo, hi]
// (values outside are clamped) in `bins` bins; pairs in the same bin count half, as ties do
// in the Mann-Whitney statistic. AUROC = P(score of a positive > score of a negative).
class AurocAccumulator {
 public:
  AurocAccumulator(double lo, double hi, int bins = 4096);
  void add(double score, bool label);
  void merge(const AurocAccumulator& other);
  std::optional<double> value() const;  // nullopt without both labels
  std::uint64_t positives() const;
  std::uint64_t negatives() const;

 private:
  double lo_, hi_;
  std::vector<std::uint64_t> pos_, neg_;
};

// ---------------------------------------------------------------------------------------------
// Layout statistics

// Branch pixels: skeleton pixels whose 8 neighbours, read around the ring N, NE, E, ..., NW,
// have >= 3 separate runs of on pixels (>= 3 skeleton neighbours not adjacent to each other in
// the ring; the 2-px staircases Zhang-Suen leaves on diagonals have 2 runs and do not count).
// Junctions = 8-connected clusters of branch pixels, each counted once.
int count_junctions(const BinaryMask& skeleton);
// Connected components of on pixels with 8-connectivity (cv::connectedComponents).
int count_components(const BinaryMask& mask);
// Fills holes: 4-connected regions of off pixels that do not touch the raster border and have
// at most max_area_px pixels. Pinholes in a road (a sliver between two carriageways that the
// lane buffers miss, decoder noise) each thin into a loop with two branch points.
BinaryMask fill_holes(const BinaryMask& mask, int max_area_px);

// Tile or window borders: a value r in rows means the border between image rows r − 1 and r
// (1 <= r < height); cols likewise.
struct SeamLines {
  std::vector<int> rows, cols;
  bool empty() const { return rows.empty() && cols.empty(); }
  // Borders every `period` px starting at `offset` (offset 0 means the first border is at period).
  static SeamLines every(int period, int height, int width, int offset = 0);
};

// The seam part of the layout statistics: Σ and count of |Δp| (p = value / 255, every class)
// over 4-neighbour pixel pairs that straddle a seam line ("border") and over all other pairs
// ("interior", inside tiles). Both pixels of a pair must be valid.
struct SeamStats {
  double border_sum = 0, interior_sum = 0;
  std::uint64_t border_pairs = 0, interior_pairs = 0;
  std::optional<double> border_mean() const;    // mean |Δp| across seams
  std::optional<double> interior_mean() const;  // mean |Δp| inside tiles
  // border_mean / interior_mean: 1 means seams are invisible, > 1 shows them. nullopt without
  // pairs on either side or when the interior mean is 0.
  std::optional<double> score() const;
  void add(const SeamStats& other);
};

// planes: kNumClasses x height x width uint8; valid: height*width or null.
SeamStats seam_stats(const std::uint8_t* planes, int height, int width, const std::uint8_t* valid,
                     const SeamLines& seams);
// The same, split by a label per pixel (height*width, -1 = left out): a pair counts towards
// label k when both of its pixels have label k. Returns `labels_count` entries.
std::vector<SeamStats> seam_stats_by_label(const std::uint8_t* planes, int height, int width,
                                           const std::uint8_t* valid, const SeamLines& seams,
                                           const std::int16_t* labels, int labels_count);

struct LayoutStatsOptions {
  int threshold = 128;  // a uint8 class value >= threshold is on (p >= 0.5 for p * 255 maps)
  SeamLines seams;      // empty: no seam score
  // Skeletons are taken on a copy padded by this many px of replicated border, then cropped:
  // without it, thinning shortens every road leaving the raster by about half its width. Raised
  // to the spur length (+ 4 px) when that is longer, so a road leaving the raster is no spur.
  int border_pad = 32;
  // Drivable skeleton: prune spurs shorter than this many metres (prune_spurs) before measuring
  // road length and counting junctions; about a road's half width. 0 = no pruning.
  double spur_prune_m = 8.0;
  // Drivable skeleton: fill holes of at most this many m² first (fill_holes; 4 m² = 16 px at
  // 0.5 m/px, far below a traffic island). Area fractions and components use the mask as is.
  // 0 = no filling.
  double fill_holes_m2 = 4.0;
  void check() const;  // throws InputError naming the field
};

// Road and divider lengths: skeletons (zhang_suen_thin on a border-padded copy, see
// LayoutStatsOptions::border_pad) measured with skeleton_length_px; the drivable skeleton is
// spur-pruned, after its pinholes are filled (LayoutStatsOptions::spur_prune_m, fill_holes_m2).
// Junctions: count_junctions.
// Raw totals, so statistics of many windows pool by add(); the per-km figures are ratios of the
// pooled totals. Lengths are of skeletons, in km; areas in km².
struct LayoutStats {
  std::uint64_t valid_pixels = 0;
  double pixel_area_m2 = kMetersPerPixel * kMetersPerPixel;
  std::array<std::uint64_t, kNumClasses> class_pixels{};
  std::uint64_t drivable_components = 0;
  double road_km = 0;          // drivable skeleton length
  std::uint64_t junctions = 0;
  double divider_km = 0;       // divider skeleton length
  std::uint64_t crossings = 0; // ped_crossing connected components
  // Seam: Σ and count of |Δp| (p = value / 255, every class) over 4-neighbour pixel pairs that
  // straddle a seam line, and over all other pairs (inside tiles). Both pixels must be valid.
  // (The fields of SeamStats, see seams().)
  double seam_border_sum = 0, seam_interior_sum = 0;
  std::uint64_t seam_border_pairs = 0, seam_interior_pairs = 0;
  std::uint64_t rasters = 0;

  double valid_km2() const { return valid_pixels * pixel_area_m2 * 1e-6; }
  double area_fraction(int c) const;                       // on / valid pixels
  std::optional<double> components_per_km2() const;        // drivable components / valid km²
  std::optional<double> junctions_per_km() const;          // / road_km
  std::optional<double> divider_per_road_km() const;       // divider_km / road_km
  std::optional<double> crossings_per_km() const;          // / road_km
  // Mean |Δp| across seams / mean |Δp| inside tiles: 1 means seams are invisible, > 1 shows
  // them. nullopt without seam lines or when the interior mean is 0.
  std::optional<double> seam_score() const;
  SeamStats seams() const;
  void add(const LayoutStats& other);
};

// planes: kNumClasses x height x width uint8 (0/255 or p * 255); valid: height*width or null.
LayoutStats layout_stats(const std::uint8_t* planes, int height, int width,
                         const std::uint8_t* valid, double resolution_m,
                         const LayoutStatsOptions& options = {});
LayoutStats layout_stats(const LayoutRaster& raster, const LayoutStatsOptions& options = {});

// ---------------------------------------------------------------------------------------------
// JSON (class names as keys; absent classes and undefined ratios are null)
nlohmann::json to_json(const IoUResult& r);
nlohmann::json to_json(const RbfMmdResult& r);
nlohmann::json to_json(const EceResult& r);
nlohmann::json to_json(const LayoutStats& s);
nlohmann::json to_json(const SeamStats& s);  // border, interior (mean |Δp|), score, pair counts

}  // namespace mapprior
