#include "mapprior/eval/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "mapprior/core/error.h"

namespace mapprior {

namespace {

std::string class_key(int c, int classes) {
  return classes == kNumClasses ? class_name(c) : "class_" + std::to_string(c);
}

nlohmann::json opt(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

std::size_t plane_pixels(int height, int width) {
  if (height <= 0 || width <= 0)
    throw InputError("metrics: window size " + std::to_string(height) + "x" +
                     std::to_string(width) + " is empty");
  return static_cast<std::size_t>(height) * width;
}

// SplitMix64: a small, well-mixed, portable generator, so subsampling is identical everywhere.
std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

inline bool on(std::uint8_t v) { return v != 0; }
inline bool on(float v) { return v >= 0.5f; }

}  // namespace

// ---------------------------------------------------------------------------------------------
// IoU

double ClassIoU::iou_at(int i) const {
  return union_[i] ? static_cast<double>(intersection[i]) / static_cast<double>(union_[i]) : 0.0;
}

IoUAccumulator::IoUAccumulator(int classes) : classes_(classes), pos_(classes), neg_(classes) {
  if (classes <= 0) throw InputError("IoU: need at least one class");
  for (auto& h : pos_) h.fill(0);
  for (auto& h : neg_) h.fill(0);
}

void IoUAccumulator::count(int c, int k, bool gt_on) { (gt_on ? pos_ : neg_)[c][k] += 1; }

void IoUAccumulator::add(const float* pred, const std::uint8_t* gt, int height, int width,
                         const std::uint8_t* valid) {
  const std::size_t n = plane_pixels(height, width);
  std::array<double, kNumIoUThresholds> t;
  for (int i = 0; i < kNumIoUThresholds; ++i) t[i] = iou_threshold(i);
  for (int c = 0; c < classes_; ++c) {
    const float* p = pred + c * n;
    const std::uint8_t* g = gt + c * n;
    for (std::size_t i = 0; i < n; ++i) {
      if (valid && !valid[i]) continue;
      int k = 0;
      while (k < kNumIoUThresholds && static_cast<double>(p[i]) >= t[k]) ++k;
      count(c, k, g[i] != 0);
    }
  }
}

void IoUAccumulator::add_u8(const std::uint8_t* pred, const std::uint8_t* gt, int height,
                            int width, const std::uint8_t* valid) {
  const std::size_t n = plane_pixels(height, width);
  std::array<int, 256> levels;  // thresholds reached by the value v = p * 255
  for (int v = 0; v < 256; ++v) {
    int k = 0;
    while (k < kNumIoUThresholds && v >= iou_threshold(k) * 255.0) ++k;
    levels[v] = k;
  }
  for (int c = 0; c < classes_; ++c) {
    const std::uint8_t* p = pred + c * n;
    const std::uint8_t* g = gt + c * n;
    for (std::size_t i = 0; i < n; ++i) {
      if (valid && !valid[i]) continue;
      count(c, levels[p[i]], g[i] != 0);
    }
  }
}

void IoUAccumulator::add(const LayoutRaster& pred, const LayoutRaster& gt) {
  if (pred.width() != gt.width() || pred.height() != gt.height())
    throw InputError("IoU: prediction is " + std::to_string(pred.width()) + "x" +
                     std::to_string(pred.height()) + " px but ground truth is " +
                     std::to_string(gt.width()) + "x" + std::to_string(gt.height()));
  if (classes_ != kNumClasses) throw InputError("IoU: a LayoutRaster has 6 classes");
  const std::size_t n = gt.plane_size();
  std::vector<std::uint8_t> valid(n, 1), g(gt.data().size());
  for (std::size_t i = 0; i < n; ++i) {
    if (!pred.valid().empty()) valid[i] &= pred.valid()[i] != 0;
    if (!gt.valid().empty()) valid[i] &= gt.valid()[i] != 0;
  }
  for (std::size_t i = 0; i < g.size(); ++i) g[i] = gt.data()[i] >= 128;
  add_u8(pred.data().data(), g.data(), gt.height(), gt.width(), valid.data());
}

void IoUAccumulator::merge(const IoUAccumulator& other) {
  if (other.classes_ != classes_) throw InputError("IoU: cannot merge different class counts");
  for (int c = 0; c < classes_; ++c)
    for (int k = 0; k <= kNumIoUThresholds; ++k) {
      pos_[c][k] += other.pos_[c][k];
      neg_[c][k] += other.neg_[c][k];
    }
}

IoUResult IoUAccumulator::result() const {
  IoUResult r;
  double sum = 0, sum_best = 0;
  int present = 0;
  for (int c = 0; c < classes_; ++c) {
    ClassIoU ci;
    for (int k = 0; k <= kNumIoUThresholds; ++k) ci.gt_pixels += pos_[c][k];
    ci.present = ci.gt_pixels > 0;
    for (int i = 0; i < kNumIoUThresholds; ++i) {
      std::uint64_t inter = 0, fp = 0;
      for (int k = i + 1; k <= kNumIoUThresholds; ++k) {
        inter += pos_[c][k];
        fp += neg_[c][k];
      }
      ci.intersection[i] = inter;
      ci.union_[i] = ci.gt_pixels + fp;
    }
    ci.iou = ci.iou_at(kIoUThreshold050);
    ci.best_iou = -1;
    for (int i = 0; i < kNumIoUThresholds; ++i)
      if (ci.iou_at(i) > ci.best_iou) {
        ci.best_iou = ci.iou_at(i);
        ci.best_threshold = iou_threshold(i);
      }
    if (ci.present) {
      sum += ci.iou;
      sum_best += ci.best_iou;
      ++present;
    }
    r.classes.push_back(ci);
  }
  if (present) {
    r.miou = sum / present;
    r.miou_best = sum_best / present;
  }
  return r;
}

// ---------------------------------------------------------------------------------------------
// MMD

LinearMmd::LinearMmd(std::size_t dims) : dims_(dims), sum_x_(dims, 0), sum_y_(dims, 0) {
  if (dims == 0) throw InputError("linear MMD: windows have no values");
}

namespace {
template <typename T>
void accumulate_on(std::vector<std::uint32_t>& sum, const T* w) {
  for (std::size_t i = 0; i < sum.size(); ++i) sum[i] += on(w[i]);
}
}  // namespace

void LinearMmd::add_real(const std::uint8_t* w) { accumulate_on(sum_x_, w), ++n_x_; }
void LinearMmd::add_real(const float* w) { accumulate_on(sum_x_, w), ++n_x_; }
void LinearMmd::add_generated(const std::uint8_t* w) { accumulate_on(sum_y_, w), ++n_y_; }
void LinearMmd::add_generated(const float* w) { accumulate_on(sum_y_, w), ++n_y_; }

void LinearMmd::add_real_of(const LinearMmd& o) {
  if (o.dims_ != dims_) throw InputError("linear MMD: windows of different sizes");
  for (std::size_t i = 0; i < dims_; ++i) sum_x_[i] += o.sum_x_[i];
  n_x_ += o.n_x_;
}

double LinearMmd::value_unbiased() const {
  if (n_x_ < 2 || n_y_ < 2)
    throw InputError("linear MMD (unbiased): need at least 2 real and 2 generated windows (have " +
                     std::to_string(n_x_) + " and " + std::to_string(n_y_) + ")");
  double xx = 0, yy = 0, xy = 0, sx = 0, sy = 0;
  for (std::size_t i = 0; i < dims_; ++i) {
    const double a = sum_x_[i], b = sum_y_[i];
    xx += a * a, yy += b * b, xy += a * b, sx += a, sy += b;
  }
  const double n = static_cast<double>(n_x_), m = static_cast<double>(n_y_);
  return (xx - sx) / (n * (n - 1)) + (yy - sy) / (m * (m - 1)) - 2 * xy / (n * m);
}

double LinearMmd::value() const {
  if (!n_x_ || !n_y_)
    throw InputError("linear MMD: need at least one real and one generated window (have " +
                     std::to_string(n_x_) + " and " + std::to_string(n_y_) + ")");
  double s = 0;
  for (std::size_t i = 0; i < dims_; ++i) {
    double d = sum_x_[i] / static_cast<double>(n_x_) - sum_y_[i] / static_cast<double>(n_y_);
    s += d * d;
  }
  return s;
}

void RbfMmdOptions::check() const {
  if (pool < 1) throw InputError("RBF MMD: pool must be >= 1, got " + std::to_string(pool));
  if (max_windows < 0 || max_windows == 1)
    throw InputError("RBF MMD: max_windows must be 0 (all) or >= 2, got " +
                     std::to_string(max_windows));
  if (sigma2 < 0) throw InputError("RBF MMD: sigma2 must be >= 0 (0 = median heuristic)");
}

RbfMmdResult rbf_mmd(const Eigen::MatrixXf& x, const Eigen::MatrixXf& y, double sigma2,
                     const std::vector<int>* y_groups,
                     std::vector<std::optional<RbfMmdResult>>* group_results) {
  const Eigen::Index n = x.cols(), m = y.cols(), N = n + m;
  if (n < 2 || m < 2)
    throw InputError("RBF MMD: need at least 2 windows in each set (have " + std::to_string(n) +
                     " and " + std::to_string(m) + ")");
  if (x.rows() != y.rows()) throw InputError("RBF MMD: the two sets have different sizes");
  Eigen::MatrixXf z(x.rows(), N);
  z << x, y;
  // Squared distances from the Gram matrix (lower triangle only): ‖a‖² + ‖b‖² − 2 a·b.
  Eigen::MatrixXf g = Eigen::MatrixXf::Zero(N, N);
  g.selfadjointView<Eigen::Lower>().rankUpdate(z.transpose());
  Eigen::VectorXd sq(N);
  for (Eigen::Index i = 0; i < N; ++i) sq[i] = g(i, i);
  auto d2 = [&](Eigen::Index i, Eigen::Index j) {  // i > j
    return std::max(0.0, sq[i] + sq[j] - 2.0 * static_cast<double>(g(i, j)));
  };
  RbfMmdResult r;
  r.n_real = static_cast<std::size_t>(n);
  r.n_generated = static_cast<std::size_t>(m);
  {
    std::vector<double> all;
    all.reserve(static_cast<std::size_t>(N) * (N - 1) / 2);
    for (Eigen::Index j = 0; j < N; ++j)
      for (Eigen::Index i = j + 1; i < N; ++i) all.push_back(d2(i, j));
    const std::size_t mid = all.size() / 2;
    std::nth_element(all.begin(), all.begin() + mid, all.end());
    double median = all[mid];
    if (all.size() % 2 == 0) median = 0.5 * (median + *std::max_element(all.begin(), all.begin() + mid));
    r.median_sq_dist = median;
    if (sigma2 <= 0) {
      sigma2 = median;
      if (sigma2 <= 0) {
        double s = 0;
        std::size_t k = 0;
        for (double v : all)
          if (v > 0) s += v, ++k;
        sigma2 = k ? s / k : 1.0;
      }
    }
  }
  r.sigma2 = sigma2;
  if (y_groups && static_cast<Eigen::Index>(y_groups->size()) != m)
    throw InputError("RBF MMD: " + std::to_string(y_groups->size()) + " group ids for " +
                     std::to_string(m) + " generated windows");
  int groups = 0;
  if (y_groups)
    for (int g : *y_groups) groups = std::max(groups, g + 1);
  auto group_of = [&](Eigen::Index i) { return (*y_groups)[static_cast<std::size_t>(i - n)]; };
  // Per group: Σ k(y, y') over pairs inside the group, Σ k(x, y) over its samples, its size.
  std::vector<double> g_kyy(groups, 0.0), g_kxy(groups, 0.0);
  std::vector<Eigen::Index> g_m(groups, 0);
  for (int g = 0; g < groups; ++g)
    g_m[g] = std::count(y_groups->begin(), y_groups->end(), g);
  const double inv = 1.0 / (2.0 * sigma2);
  double kxx = 0, kyy = 0, kxy = 0;
  for (Eigen::Index j = 0; j < N; ++j)
    for (Eigen::Index i = j + 1; i < N; ++i) {
      const double k = std::exp(-d2(i, j) * inv);
      if (i < n) {
        kxx += k;  // both real (j < i < n)
      } else if (j >= n) {  // both generated
        kyy += k;
        if (groups) {
          const int g = group_of(i);
          if (g >= 0 && g == group_of(j)) g_kyy[g] += k;
        }
      } else {  // i generated, j real
        kxy += k;
        if (groups && group_of(i) >= 0) g_kxy[group_of(i)] += k;
      }
    }
  // Off-diagonal sums cover i < j once: Σ_{i≠j} = 2 × that.
  auto mmd2 = [n](double sxx, double syy, double sxy, Eigen::Index mm) {
    return 2 * sxx / (double(n) * (n - 1)) + 2 * syy / (double(mm) * (mm - 1)) -
           2 * sxy / (double(n) * mm);
  };
  r.mmd2 = mmd2(kxx, kyy, kxy, m);
  if (group_results) {
    group_results->assign(groups, std::nullopt);
    for (int g = 0; g < groups; ++g) {
      if (g_m[g] < 2) continue;
      RbfMmdResult gr = r;
      gr.n_generated = static_cast<std::size_t>(g_m[g]);
      gr.mmd2 = mmd2(kxx, g_kyy[g], g_kxy[g], g_m[g]);
      (*group_results)[g] = gr;
    }
  }
  return r;
}

RbfMmd::RbfMmd(int classes, int height, int width, RbfMmdOptions options)
    : classes_(classes), height_(height), width_(width), options_(options) {
  options_.check();
  if (classes <= 0 || height <= 0 || width <= 0) throw InputError("RBF MMD: empty window size");
  if (height % options_.pool || width % options_.pool)
    throw InputError("RBF MMD: window " + std::to_string(height) + "x" + std::to_string(width) +
                     " does not divide by the pooling factor " + std::to_string(options_.pool));
  dims_ = static_cast<std::size_t>(classes) * (height / options_.pool) * (width / options_.pool);
  rng_state_ = options_.seed;
}

template <typename T>
void RbfMmd::add(Set& set, const T* w, int group) {
  ++set.seen;
  std::size_t slot = set.kept.size();
  const std::size_t cap = static_cast<std::size_t>(options_.max_windows);
  if (cap && set.kept.size() >= cap) {  // reservoir sampling (Algorithm R)
    const std::uint64_t j = splitmix64(rng_state_) % set.seen;
    if (j >= cap) return;
    slot = static_cast<std::size_t>(j);
  }
  const int p = options_.pool, ph = height_ / p, pw = width_ / p;
  std::vector<float> v(dims_, 0.0f);
  const float scale = 1.0f / static_cast<float>(p * p);
  for (int c = 0; c < classes_; ++c)
    for (int r = 0; r < height_; ++r) {
      const T* row = w + (static_cast<std::size_t>(c) * height_ + r) * width_;
      float* out = v.data() + (static_cast<std::size_t>(c) * ph + r / p) * pw;
      for (int x = 0; x < width_; ++x) out[x / p] += on(row[x]) ? scale : 0.0f;
    }
  if (slot == set.kept.size()) {
    set.kept.push_back(std::move(v));
    set.group.push_back(group);
  } else {
    set.kept[slot] = std::move(v);
    set.group[slot] = group;
  }
}

void RbfMmd::add_real(const std::uint8_t* w) { add(real_, w, -1); }
void RbfMmd::add_real(const float* w) { add(real_, w, -1); }
void RbfMmd::add_generated(const std::uint8_t* w, int group) { add(generated_, w, group); }
void RbfMmd::add_generated(const float* w, int group) { add(generated_, w, group); }

RbfMmdResult RbfMmd::result(std::vector<std::optional<RbfMmdResult>>* groups) const {
  auto to_matrix = [&](const Set& s) {
    Eigen::MatrixXf m(static_cast<Eigen::Index>(dims_), static_cast<Eigen::Index>(s.kept.size()));
    for (std::size_t j = 0; j < s.kept.size(); ++j)
      m.col(static_cast<Eigen::Index>(j)) =
          Eigen::Map<const Eigen::VectorXf>(s.kept[j].data(), static_cast<Eigen::Index>(dims_));
    return m;
  };
  return rbf_mmd(to_matrix(real_), to_matrix(generated_), options_.sigma2,
                 groups ? &generated_.group : nullptr, groups);
}

// ---------------------------------------------------------------------------------------------
// ECE

EceAccumulator::EceAccumulator(int classes, int bins)
    : classes_(classes), bins_(bins), hist_(classes, std::vector<EceBin>(bins)) {
  if (classes <= 0 || bins <= 0) throw InputError("ECE: need at least one class and one bin");
}

void EceAccumulator::add(const float* prob, const std::uint8_t* gt, int height, int width,
                         const std::uint8_t* valid) {
  const std::size_t n = plane_pixels(height, width);
  for (int c = 0; c < classes_; ++c)
    for (std::size_t i = 0; i < n; ++i) {
      if (valid && !valid[i]) continue;
      const float p = prob[c * n + i];
      if (!(p >= 0.0f && p <= 1.0f))
        throw InputError("ECE: probability " + std::to_string(p) + " of class " +
                         class_key(c, classes_) + " is outside [0, 1]");
      EceBin& b = hist_[c][std::min(static_cast<int>(p * bins_), bins_ - 1)];
      ++b.n;
      b.sum_p += p;
      b.on += gt[c * n + i] != 0;
    }
}

void EceAccumulator::add_u8(const std::uint8_t* prob, const std::uint8_t* gt, int height,
                            int width, const std::uint8_t* valid) {
  const std::size_t n = plane_pixels(height, width);
  for (int c = 0; c < classes_; ++c)
    for (std::size_t i = 0; i < n; ++i) {
      if (valid && !valid[i]) continue;
      const double p = prob[c * n + i] / 255.0;
      EceBin& b = hist_[c][std::min(static_cast<int>(p * bins_), bins_ - 1)];
      ++b.n;
      b.sum_p += p;
      b.on += gt[c * n + i] != 0;
    }
}

AurocAccumulator::AurocAccumulator(double lo, double hi, int bins)
    : lo_(lo), hi_(hi), pos_(static_cast<std::size_t>(std::max(1, bins)), 0),
      neg_(static_cast<std::size_t>(std::max(1, bins)), 0) {
  if (!(hi > lo)) throw InputError("AUROC: score range must have hi > lo");
}

void AurocAccumulator::add(double score, bool label) {
  const int n = static_cast<int>(pos_.size());
  int b = std::isfinite(score) ? static_cast<int>((score - lo_) / (hi_ - lo_) * n) : 0;
  b = std::clamp(b, 0, n - 1);
  (label ? pos_ : neg_)[static_cast<std::size_t>(b)]++;
}

void AurocAccumulator::merge(const AurocAccumulator& o) {
  if (o.pos_.size() != pos_.size()) throw InputError("AUROC: merging accumulators of other bins");
  for (std::size_t i = 0; i < pos_.size(); ++i) pos_[i] += o.pos_[i], neg_[i] += o.neg_[i];
}

std::uint64_t AurocAccumulator::positives() const {
  return std::accumulate(pos_.begin(), pos_.end(), std::uint64_t{0});
}
std::uint64_t AurocAccumulator::negatives() const {
  return std::accumulate(neg_.begin(), neg_.end(), std::uint64_t{0});
}

std::optional<double> AurocAccumulator::value() const {
  const double P = static_cast<double>(positives()), N = static_cast<double>(negatives());
  if (P == 0 || N == 0) return std::nullopt;
  double below = 0, sum = 0;  // negatives in lower bins
  for (std::size_t i = 0; i < pos_.size(); ++i) {
    sum += static_cast<double>(pos_[i]) * (below + 0.5 * static_cast<double>(neg_[i]));
    below += static_cast<double>(neg_[i]);
  }
  return sum / (P * N);
}

EceResult EceAccumulator::result() const {
  auto ece_of = [](const std::vector<EceBin>& bins) -> std::optional<double> {
    std::uint64_t n = 0;
    double s = 0;
    for (const EceBin& b : bins) {
      if (!b.n) continue;
      n += b.n;
      s += std::abs(static_cast<double>(b.on) - b.sum_p);  // n_b |acc_b − conf_b|
    }
    if (!n) return std::nullopt;
    return s / static_cast<double>(n);
  };
  EceResult r;
  r.bins.assign(bins_, EceBin{});
  std::vector<EceBin> all(bins_);
  for (int c = 0; c < classes_; ++c) {
    bool present = false;
    for (const EceBin& b : hist_[c]) present |= b.on > 0;
    r.present.push_back(present);
    r.class_ece.push_back(ece_of(hist_[c]));
    for (int b = 0; b < bins_; ++b) {
      auto add = [&](EceBin& to) {
        to.n += hist_[c][b].n;
        to.sum_p += hist_[c][b].sum_p;
        to.on += hist_[c][b].on;
      };
      add(all[b]);
      if (present) add(r.bins[b]);
    }
  }
  r.ece = ece_of(r.bins);
  r.ece_all = ece_of(all);
  return r;
}

// ---------------------------------------------------------------------------------------------
// Layout statistics

namespace {

cv::Mat to_mat(const BinaryMask& m) {
  cv::Mat out(m.height, m.width, CV_8U);
  for (int r = 0; r < m.height; ++r)
    for (int c = 0; c < m.width; ++c) out.at<std::uint8_t>(r, c) = m.at(r, c) ? 1 : 0;
  return out;
}

}  // namespace

int count_components(const BinaryMask& mask) {
  if (mask.data.empty()) return 0;
  cv::Mat labels;
  return cv::connectedComponents(to_mat(mask), labels, 8, CV_32S) - 1;
}

int count_junctions(const BinaryMask& s) {
  BinaryMask branch(s.width, s.height);
  int nb[8];
  for (int r = 0; r < s.height; ++r)
    for (int c = 0; c < s.width; ++c) {
      if (!s.at(r, c)) continue;
      ring_neighbours(s, r, c, nb);
      if (ring_runs(nb) >= 3) branch.at(r, c) = 1;
    }
  return count_components(branch);
}

BinaryMask fill_holes(const BinaryMask& mask, int max_area_px) {
  BinaryMask out(mask.width, mask.height);
  for (std::size_t i = 0; i < mask.data.size(); ++i) out.data[i] = mask.data[i] ? 1 : 0;
  if (max_area_px <= 0 || mask.data.empty()) return out;
  cv::Mat off(mask.height, mask.width, CV_8U), labels, stats, centroids;
  for (int r = 0; r < mask.height; ++r)
    for (int c = 0; c < mask.width; ++c) off.at<std::uint8_t>(r, c) = mask.at(r, c) ? 0 : 1;
  // 4-connected background: the dual of the 8-connected foreground.
  const int n = cv::connectedComponentsWithStats(off, labels, stats, centroids, 4, CV_32S);
  std::vector<char> fill(n, 0);
  for (int k = 1; k < n; ++k) {
    const int x = stats.at<int>(k, cv::CC_STAT_LEFT), y = stats.at<int>(k, cv::CC_STAT_TOP);
    const int w = stats.at<int>(k, cv::CC_STAT_WIDTH), h = stats.at<int>(k, cv::CC_STAT_HEIGHT);
    const bool inside = x > 0 && y > 0 && x + w < mask.width && y + h < mask.height;
    fill[k] = inside && stats.at<int>(k, cv::CC_STAT_AREA) <= max_area_px;
  }
  for (int r = 0; r < mask.height; ++r)
    for (int c = 0; c < mask.width; ++c)
      if (fill[labels.at<int>(r, c)]) out.at(r, c) = 1;
  return out;
}

SeamLines SeamLines::every(int period, int height, int width, int offset) {
  if (period <= 0) throw InputError("seam lines: period must be > 0 px");
  SeamLines s;
  const int first = ((offset % period) + period) % period;
  for (int r = first ? first : period; r < height; r += period) s.rows.push_back(r);
  for (int c = first ? first : period; c < width; c += period) s.cols.push_back(c);
  return s;
}

double LayoutStats::area_fraction(int c) const {
  return valid_pixels ? static_cast<double>(class_pixels[c]) / valid_pixels : 0.0;
}
std::optional<double> LayoutStats::components_per_km2() const {
  if (!valid_pixels) return std::nullopt;
  return drivable_components / valid_km2();
}
std::optional<double> LayoutStats::junctions_per_km() const {
  if (road_km <= 0) return std::nullopt;
  return junctions / road_km;
}
std::optional<double> LayoutStats::divider_per_road_km() const {
  if (road_km <= 0) return std::nullopt;
  return divider_km / road_km;
}
std::optional<double> LayoutStats::crossings_per_km() const {
  if (road_km <= 0) return std::nullopt;
  return crossings / road_km;
}
std::optional<double> LayoutStats::seam_score() const { return seams().score(); }

SeamStats LayoutStats::seams() const {
  SeamStats s;
  s.border_sum = seam_border_sum;
  s.interior_sum = seam_interior_sum;
  s.border_pairs = seam_border_pairs;
  s.interior_pairs = seam_interior_pairs;
  return s;
}

std::optional<double> SeamStats::border_mean() const {
  if (!border_pairs) return std::nullopt;
  return border_sum / static_cast<double>(border_pairs);
}
std::optional<double> SeamStats::interior_mean() const {
  if (!interior_pairs) return std::nullopt;
  return interior_sum / static_cast<double>(interior_pairs);
}
std::optional<double> SeamStats::score() const {
  if (!border_pairs || !interior_pairs || interior_sum <= 0) return std::nullopt;
  return *border_mean() / *interior_mean();
}
void SeamStats::add(const SeamStats& o) {
  border_sum += o.border_sum;
  interior_sum += o.interior_sum;
  border_pairs += o.border_pairs;
  interior_pairs += o.interior_pairs;
}

std::vector<SeamStats> seam_stats_by_label(const std::uint8_t* planes, int height, int width,
                                           const std::uint8_t* valid, const SeamLines& seams,
                                           const std::int16_t* labels, int labels_count) {
  const std::size_t n = plane_pixels(height, width);
  std::vector<SeamStats> out(std::max(0, labels_count));
  if (out.empty()) return out;
  std::vector<char> border_row(height, 0), border_col(width, 0);
  for (int r : seams.rows)
    if (r >= 1 && r < height) border_row[r] = 1;
  for (int c : seams.cols)
    if (c >= 1 && c < width) border_col[c] = 1;
  // Label of pixel i, or -1 when it is invalid or left out.
  auto label = [&](std::size_t i) -> int {
    if (valid && !valid[i]) return -1;
    const int k = labels ? labels[i] : 0;
    return k < labels_count ? k : -1;
  };
  for (int cl = 0; cl < kNumClasses; ++cl) {
    const std::uint8_t* p = planes + cl * n;
    for (int r = 0; r < height; ++r)
      for (int c = 0; c < width; ++c) {
        const std::size_t i = static_cast<std::size_t>(r) * width + c;
        const int k = label(i);
        if (k < 0) continue;
        SeamStats& s = out[k];
        if (c > 0 && label(i - 1) == k) {  // horizontal pair (r, c-1)-(r, c)
          const double d = std::abs(int(p[i]) - int(p[i - 1])) / 255.0;
          if (border_col[c]) s.border_sum += d, ++s.border_pairs;
          else s.interior_sum += d, ++s.interior_pairs;
        }
        if (r > 0 && label(i - width) == k) {  // vertical pair (r-1, c)-(r, c)
          const double d = std::abs(int(p[i]) - int(p[i - width])) / 255.0;
          if (border_row[r]) s.border_sum += d, ++s.border_pairs;
          else s.interior_sum += d, ++s.interior_pairs;
        }
      }
  }
  return out;
}

SeamStats seam_stats(const std::uint8_t* planes, int height, int width, const std::uint8_t* valid,
                     const SeamLines& seams) {
  return seam_stats_by_label(planes, height, width, valid, seams, nullptr, 1)[0];
}

void LayoutStatsOptions::check() const {
  if (threshold < 1 || threshold > 255)
    throw InputError("layout statistics: threshold must be in 1..255, got " +
                     std::to_string(threshold));
  if (border_pad < 0) throw InputError("layout statistics: border_pad must be >= 0 px");
  if (!(spur_prune_m >= 0) || spur_prune_m > 100)
    throw InputError("layout statistics: spur_prune_m must be in [0, 100] m (0 = no pruning), "
                     "got " + std::to_string(spur_prune_m));
  if (!(fill_holes_m2 >= 0))
    throw InputError("layout statistics: fill_holes_m2 must be >= 0 m² (0 = no filling), got " +
                     std::to_string(fill_holes_m2));
}

void LayoutStats::add(const LayoutStats& o) {
  if (rasters && o.rasters && std::abs(o.pixel_area_m2 - pixel_area_m2) > 1e-12)
    throw InputError("layout statistics: cannot pool rasters of different resolutions");
  if (!rasters) pixel_area_m2 = o.pixel_area_m2;
  valid_pixels += o.valid_pixels;
  for (int c = 0; c < kNumClasses; ++c) class_pixels[c] += o.class_pixels[c];
  drivable_components += o.drivable_components;
  road_km += o.road_km;
  junctions += o.junctions;
  divider_km += o.divider_km;
  crossings += o.crossings;
  seam_border_sum += o.seam_border_sum;
  seam_interior_sum += o.seam_interior_sum;
  seam_border_pairs += o.seam_border_pairs;
  seam_interior_pairs += o.seam_interior_pairs;
  rasters += o.rasters;
}

LayoutStats layout_stats(const std::uint8_t* planes, int height, int width,
                         const std::uint8_t* valid, double resolution_m,
                         const LayoutStatsOptions& options) {
  const std::size_t n = plane_pixels(height, width);
  if (!(resolution_m > 0)) throw InputError("layout statistics: resolution must be > 0 m");
  options.check();
  LayoutStats s;
  s.rasters = 1;
  s.pixel_area_m2 = resolution_m * resolution_m;
  auto ok = [&](std::size_t i) { return !valid || valid[i]; };
  auto mask_of = [&](int c) {
    BinaryMask m(width, height);
    const std::uint8_t* p = planes + c * n;
    for (std::size_t i = 0; i < n; ++i) m.data[i] = ok(i) && p[i] >= options.threshold;
    return m;
  };
  for (std::size_t i = 0; i < n; ++i) s.valid_pixels += ok(i);
  for (int c = 0; c < kNumClasses; ++c) {
    const std::uint8_t* p = planes + c * n;
    for (std::size_t i = 0; i < n; ++i) s.class_pixels[c] += ok(i) && p[i] >= options.threshold;
  }
  const double km_per_px = resolution_m * 1e-3;
  {
    BinaryMask drivable = mask_of(static_cast<int>(LayoutClass::kDrivable));
    s.drivable_components = static_cast<std::uint64_t>(count_components(drivable));
    const int hole_px =
        static_cast<int>(std::floor(options.fill_holes_m2 / s.pixel_area_m2 + 1e-9));
    BinaryMask skel = thin_padded(fill_holes(drivable, hole_px), options.border_pad,
                                  options.spur_prune_m / resolution_m);
    s.road_km = skeleton_length_px(skel) * km_per_px;
    s.junctions = static_cast<std::uint64_t>(count_junctions(skel));
  }
  s.divider_km =
      skeleton_length_px(thin_padded(mask_of(static_cast<int>(LayoutClass::kDivider)),
                                     options.border_pad)) *
      km_per_px;
  s.crossings =
      static_cast<std::uint64_t>(count_components(mask_of(static_cast<int>(LayoutClass::kPedCrossing))));

  if (!options.seams.empty()) {
    const SeamStats seam = seam_stats(planes, height, width, valid, options.seams);
    s.seam_border_sum = seam.border_sum;
    s.seam_interior_sum = seam.interior_sum;
    s.seam_border_pairs = seam.border_pairs;
    s.seam_interior_pairs = seam.interior_pairs;
  }
  return s;
}

LayoutStats layout_stats(const LayoutRaster& raster, const LayoutStatsOptions& options) {
  return layout_stats(raster.data().data(), raster.height(), raster.width(),
                      raster.valid().empty() ? nullptr : raster.valid().data(),
                      raster.geo.resolution, options);
}

// ---------------------------------------------------------------------------------------------
// JSON

nlohmann::json to_json(const IoUResult& r) {
  nlohmann::json j, cls = nlohmann::json::object();
  const int n = static_cast<int>(r.classes.size());
  for (int c = 0; c < n; ++c) {
    const ClassIoU& ci = r.classes[c];
    nlohmann::json e;
    e["present"] = ci.present;
    e["gt_pixels"] = ci.gt_pixels;
    e["iou"] = ci.present ? nlohmann::json(ci.iou) : nlohmann::json(nullptr);
    e["best_iou"] = ci.present ? nlohmann::json(ci.best_iou) : nlohmann::json(nullptr);
    e["best_threshold"] =
        ci.present ? nlohmann::json(ci.best_threshold) : nlohmann::json(nullptr);
    cls[class_key(c, n)] = e;
  }
  j["classes"] = cls;
  j["miou"] = opt(r.miou);
  j["miou_best_threshold"] = opt(r.miou_best);
  j["threshold"] = 0.5;
  return j;
}

nlohmann::json to_json(const RbfMmdResult& r) {
  return {{"mmd2", r.mmd2},
          {"estimator", "unbiased U-statistic"},
          {"kernel", "exp(-d^2 / (2 sigma2))"},
          {"sigma2", r.sigma2},
          {"median_sq_dist", r.median_sq_dist},
          {"n_real", r.n_real},
          {"n_generated", r.n_generated}};
}

nlohmann::json to_json(const EceResult& r) {
  nlohmann::json j, cls = nlohmann::json::object();
  const int n = static_cast<int>(r.class_ece.size());
  for (int c = 0; c < n; ++c)
    cls[class_key(c, n)] = r.present[c] ? opt(r.class_ece[c]) : nlohmann::json(nullptr);
  j["ece"] = opt(r.ece);
  j["ece_all_classes"] = opt(r.ece_all);
  j["classes"] = cls;
  j["bins"] = r.bins.size();
  return j;
}

nlohmann::json to_json(const LayoutStats& s) {
  nlohmann::json j, area = nlohmann::json::object();
  for (int c = 0; c < kNumClasses; ++c) area[class_name(c)] = s.area_fraction(c);
  j["rasters"] = s.rasters;
  j["valid_km2"] = s.valid_km2();
  j["area_fraction"] = area;
  j["drivable_components"] = s.drivable_components;
  j["drivable_components_per_km2"] = opt(s.components_per_km2());
  j["road_km"] = s.road_km;
  j["junctions"] = s.junctions;
  j["junctions_per_km"] = opt(s.junctions_per_km());
  j["divider_km"] = s.divider_km;
  j["divider_km_per_road_km"] = opt(s.divider_per_road_km());
  j["crossings"] = s.crossings;
  j["crossings_per_km"] = opt(s.crossings_per_km());
  j["seam_score"] = opt(s.seam_score());
  return j;
}

nlohmann::json to_json(const SeamStats& s) {
  return {{"score", opt(s.score())},
          {"border", opt(s.border_mean())},
          {"interior", opt(s.interior_mean())},
          {"border_pairs", s.border_pairs},
          {"interior_pairs", s.interior_pairs}};
}

}  // namespace mapprior
