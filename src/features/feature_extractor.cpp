#include "hdpv/features/feature_extractor.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <numeric>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace hdpv::features {

void FeatureExtractorOptions::Check() const {
  using core::CheckOption;
  CheckOption(n_features > 0, "n_features", "must be > 0");
  CheckOption(scale_factor > 1.0 && scale_factor <= 2.0, "scale_factor", "must be in (1, 2]");
  CheckOption(keypoint_sigma_px > 0 && keypoint_sigma_px <= 10, "keypoint_sigma_px", "must be in (0, 10]");
  CheckOption(n_levels >= 1 && n_levels <= 16, "n_levels", "must be in [1, 16]");
  CheckOption(fast_threshold >= 1 && fast_threshold <= 255, "fast_threshold", "must be in [1, 255]");
  CheckOption(min_fast_threshold >= 1 && min_fast_threshold <= fast_threshold, "min_fast_threshold",
              "must be in [1, fast_threshold]");
  CheckOption(grid_cols >= 1 && grid_cols <= 1024, "grid_cols", "must be in [1, 1024]");
  CheckOption(grid_rows >= 1 && grid_rows <= 1024, "grid_rows", "must be in [1, 1024]");
  core::CheckSection("sky", sky);
  core::CheckSection("ego_mask", ego_mask);
  CheckOption(oversample >= 1.0 && oversample <= 20.0, "oversample", "must be in [1, 20]");
  CheckOption(mask_top_fraction >= 0 && mask_top_fraction < 1, "mask_top_fraction", "must be in [0, 1)");
  CheckOption(mask_bottom_fraction >= 0 && mask_top_fraction + mask_bottom_fraction < 1,
              "mask_bottom_fraction", "must be >= 0 with mask_top_fraction + this < 1");
}

FeatureExtractor::FeatureExtractor(const Options& options) : options_(options) {
  options_.Check();
  if (!options_.mask_path.empty()) {
    mask_png_ = cv::imread(options_.mask_path, cv::IMREAD_GRAYSCALE);
    HDPV_INPUT_CHECK(!mask_png_.empty(),
                     options_.mask_path << ": cannot read the feature mask (features.mask_path)");
    mask_cache_ = BuildMask(mask_png_.cols, mask_png_.rows);
  }
}

void FeatureExtractor::SetMaskImage(const cv::Mat& usable) {
  HDPV_CHECK(usable.type() == CV_8U && !usable.empty(), "SetMaskImage: CV_8U mask expected");
  mask_png_ = usable.clone();
  mask_cache_ = BuildMask(mask_png_.cols, mask_png_.rows);
}

cv::Mat FeatureExtractor::Mask(int width, int height) const {
  // Every frame of a sequence has the mask image's size: built once.
  if (!mask_cache_.empty() && mask_cache_.cols == width && mask_cache_.rows == height) return mask_cache_;
  return BuildMask(width, height);
}

cv::Mat FeatureExtractor::BuildMask(int width, int height) const {
  cv::Mat mask(height, width, CV_8U, cv::Scalar(255));
  const int top = static_cast<int>(std::floor(options_.mask_top_fraction * height));
  const int bottom = static_cast<int>(std::floor(options_.mask_bottom_fraction * height));
  if (top > 0) mask.rowRange(0, std::min(top, height)).setTo(0);
  if (bottom > 0) mask.rowRange(std::max(0, height - bottom), height).setTo(0);
  if (!mask_png_.empty()) {
    cv::Mat png = mask_png_;
    if (png.size() != mask.size()) cv::resize(mask_png_, png, mask.size(), 0, 0, cv::INTER_NEAREST);
    mask.setTo(0, png == 0);
  }
  return mask;
}

namespace {

constexpr int kEdge = 31;       // ORB patch size: keypoints stay this far off a level's unpadded borders
constexpr int kPad = 32;        // columns added each side of every level (>= kEdge: cv::ORB keeps them all)
constexpr int kHalfPatch = 15;  // radius of the orientation disc
constexpr int kHarrisBlock = 7;

struct Corner {
  int x, y;  // level pixel, unpadded coordinates
  int cell;
  float fast;    // FAST score
  float harris;  // set for the kept ones
};

struct Level {
  cv::Mat padded;  // CV_8U, kPad extra columns each side
  float scale = 1;
  int w = 0, h = 0;
  double sx = 1, sy = 1;  // level-0 pixels per level pixel, exactly (w0 / w, h0 / h)
  // Level pixel centre -> level-0 OpenCV image coordinates. cv::resize aligns
  // pixel centres, so a level pixel's centre x + 0.5 (continuous) is at
  // (x + 0.5) * sx in level 0, whose pixel centres sit at integers - 0.5. The
  // plain x * scale is off by 0.5 (scale - 1) plus the rounding of the level
  // size: up to 1.3 px at level 7, a bias that changed with the level a
  // landmark was seen at and so with the distance to it.
  cv::Point2f ToImage(int x, int y) const {
    return {static_cast<float>((x + 0.5) * sx - 0.5), static_cast<float>((y + 0.5) * sy - 0.5)};
  }
  int y_lo = 0, y_hi = 0;       // rows that may hold corners, [y_lo, y_hi)
  std::vector<Corner> corners;  // all FAST corners in the usable area
  std::vector<Corner> kept;     // after the per-cell cut, with Harris responses
  const std::uint8_t* at(int x, int y) const { return padded.ptr<std::uint8_t>(y) + kPad + x; }
};

// Strongest first; ties by position then level, so the order is total.
bool Stronger(const cv::KeyPoint& a, const cv::KeyPoint& b) {
  if (a.response != b.response) return a.response > b.response;
  if (a.pt.y != b.pt.y) return a.pt.y < b.pt.y;
  if (a.pt.x != b.pt.x) return a.pt.x < b.pt.x;
  return a.octave < b.octave;
}

bool FastBetter(const Corner& a, const Corner& b) {
  if (a.fast != b.fast) return a.fast > b.fast;
  if (a.y != b.y) return a.y < b.y;
  return a.x < b.x;
}

// Harris corner response over a kHarrisBlock block of 3x3 Sobel gradients,
// scaled like cv::ORB's so values are comparable in size.
float HarrisResponse(const Level& lv, int x, int y) {
  constexpr int r = kHarrisBlock / 2;
  const int step = static_cast<int>(lv.padded.step1());
  std::int64_t a = 0, b = 0, c = 0;
  for (int dy = -r; dy <= r; ++dy) {
    const std::uint8_t* p = lv.at(x - r, y + dy);
    for (int dx = 0; dx < kHarrisBlock; ++dx, ++p) {
      const int ix = (p[1 - step] - p[-1 - step]) + 2 * (p[1] - p[-1]) + (p[1 + step] - p[-1 + step]);
      const int iy = (p[step - 1] - p[-step - 1]) + 2 * (p[step] - p[-step]) + (p[step + 1] - p[-step + 1]);
      a += ix * ix;
      b += iy * iy;
      c += ix * iy;
    }
  }
  constexpr double kScale = 1.0 / (4.0 * kHarrisBlock * 255.0);
  constexpr double kScale4 = kScale * kScale * kScale * kScale;
  const double da = static_cast<double>(a), db = static_cast<double>(b), dc = static_cast<double>(c);
  return static_cast<float>((da * db - dc * dc - 0.04 * (da + db) * (da + db)) * kScale4);
}

// Half-widths of the orientation disc: u^2 + v^2 <= r^2 + r, symmetric in u and v.
const std::vector<int>& DiscHalfWidths() {
  static const std::vector<int> umax = [] {
    std::vector<int> u(kHalfPatch + 1);
    for (int v = 0; v <= kHalfPatch; ++v)
      u[v] = static_cast<int>(std::floor(std::sqrt(double(kHalfPatch * kHalfPatch + kHalfPatch - v * v))));
    return u;
  }();
  return umax;
}

float Orientation(const Level& lv, int x, int y) {
  const std::vector<int>& umax = DiscHalfWidths();
  const int step = static_cast<int>(lv.padded.step1());
  const std::uint8_t* c = lv.at(x, y);
  int m10 = 0, m01 = 0;
  for (int u = -kHalfPatch; u <= kHalfPatch; ++u) m10 += u * c[u];
  for (int v = 1; v <= kHalfPatch; ++v) {
    int vsum = 0;
    for (int u = -umax[v]; u <= umax[v]; ++u) {
      const int below = c[u + v * step], above = c[u - v * step];
      vsum += below - above;
      m10 += u * (below + above);
    }
    m01 += v * vsum;
  }
  return cv::fastAtan2(static_cast<float>(m01), static_cast<float>(m10));
}

void ForLevels(int n, bool parallel, const std::function<void(int)>& f) {
  if (!parallel || n == 1) {
    for (int l = 0; l < n; ++l) f(l);
    return;
  }
  cv::parallel_for_(
      cv::Range(0, n),
      [&](const cv::Range& r) {
        for (int l = r.start; l < r.end; ++l) f(l);
      },
      n);
}

// What every detection step of one frame needs to know: the level-0 size,
// the usable mask, the sky distance and the grid.
struct DetectionFrame {
  const FeatureExtractorOptions& o;
  int w, h;
  cv::Mat mask;      // level 0, 0 = unusable
  cv::Mat sky_dist;  // level 0 distance to the sky (empty: no sky test)
  double sky_margin = 0;
  int n_cells() const { return o.grid_cols * o.grid_rows; }
  int CellOf(float x, float y) const {  // level-0 image coordinates
    const int cx = std::clamp(static_cast<int>((x + 0.5f) * o.grid_cols / w), 0, o.grid_cols - 1);
    const int cy = std::clamp(static_cast<int>((y + 0.5f) * o.grid_rows / h), 0, o.grid_rows - 1);
    return cy * o.grid_cols + cx;
  }
};

// The image pyramid, each level padded by kPad columns (wrapped across the
// panorama's seam or reflected), with the rows that may hold corners: those
// of the usable mask, plus a pixel, inside the ORB border.
std::vector<Level> BuildPyramid(const DetectionFrame& f, const cv::Mat& gray,
                                const std::vector<float>& level_scale) {
  const FeatureExtractorOptions& o = f.o;
  const int n_levels = o.n_levels;
  // Rows holding any usable pixel bound the detection at every level.
  int mask_lo = f.h, mask_hi = 0;
  for (int y = 0; y < f.h; ++y)
    if (cv::countNonZero(f.mask.row(y)) > 0) {
      mask_lo = std::min(mask_lo, y);
      mask_hi = y + 1;
    }
  // Frame-sized buffers are reused between frames of one thread: fresh pages
  // cost more than the work on them.
  thread_local std::vector<cv::Mat> level_bufs;
  const int border_type = o.wrap_seam ? cv::BORDER_WRAP : cv::BORDER_REFLECT_101;
  if (level_bufs.size() < static_cast<size_t>(n_levels)) level_bufs.resize(static_cast<size_t>(n_levels));
  std::vector<Level> levels(static_cast<size_t>(n_levels));
  cv::Mat prev = gray;
  for (int l = 0; l < n_levels; ++l) {
    Level& lv = levels[l];
    lv.scale = level_scale[l];
    cv::Mat cur;
    if (l == 0) {
      cur = gray;
    } else {
      const double inv = 1.0 / std::pow(o.scale_factor, l);
      const cv::Size sz(cvRound(f.w * inv), cvRound(f.h * inv));
      if (sz.width < 1 || sz.height < 1) break;
      cv::resize(prev, cur, sz, 0, 0, cv::INTER_LINEAR_EXACT);
    }
    cv::copyMakeBorder(cur, level_bufs[l], 0, 0, kPad, kPad, border_type);
    lv.padded = level_bufs[l];
    lv.w = cur.cols;
    lv.h = cur.rows;
    lv.sx = static_cast<double>(f.w) / lv.w;
    lv.sy = static_cast<double>(f.h) / lv.h;
    prev = lv.padded.colRange(kPad, kPad + lv.w);
    const int lo = static_cast<int>(std::floor(mask_lo / lv.scale)) - 1;
    const int hi = static_cast<int>(std::ceil(mask_hi / lv.scale)) + 1;
    lv.y_lo = std::max(kEdge, lo);
    lv.y_hi = std::min(lv.h - kEdge, hi);
  }
  return levels;
}

// FAST (non-max suppressed) over the level pixels r (level coordinates,
// clipped to where corners may be), keeping those in the usable mask whose
// cell passes keep(cell).
template <class Keep>
void Detect(const DetectionFrame& f, const Level& lv, cv::Rect r, int threshold, const Keep& keep,
            std::vector<Corner>* out) {
  const FeatureExtractorOptions& o = f.o;
  const cv::Rect allowed(o.wrap_seam ? 0 : kEdge, lv.y_lo, o.wrap_seam ? lv.w : lv.w - 2 * kEdge,
                         lv.y_hi - lv.y_lo);
  if (allowed.width <= 0 || allowed.height <= 0) return;
  r &= allowed;
  if (r.empty()) return;
  // 4 = FAST's 3-pixel circle + 1, so non-max suppression sees every
  // neighbour: the corners in r are those of a FAST over the whole level.
  const cv::Rect roi(kPad + r.x - 4, r.y - 4, r.width + 8, r.height + 8);
  std::vector<cv::KeyPoint> kps;
  cv::FAST(lv.padded(roi), kps, threshold, true);
  for (const auto& kp : kps) {
    const int x = static_cast<int>(kp.pt.x) + roi.x - kPad, y = static_cast<int>(kp.pt.y) + roi.y;
    if (!r.contains(cv::Point(x, y))) continue;
    const cv::Point2f p0 = lv.ToImage(x, y);
    const float x0 = p0.x, y0 = p0.y;
    const int cell = f.CellOf(x0, y0);
    if (!keep(cell)) continue;
    const int mx = std::min(f.w - 1, static_cast<int>(x0 + 0.5f));
    const int my = std::min(f.h - 1, static_cast<int>(y0 + 0.5f));
    if (!f.mask.at<std::uint8_t>(my, mx)) continue;
    if (!f.sky_dist.empty() && f.sky_dist.at<float>(my, mx) <= f.sky_margin * lv.scale) continue;
    out->push_back({x, y, cell, kp.response, 0.f});
  }
}

// The cells with any usable pixel, the features each may have (share), and
// those of them short of `share` corners at fast_threshold (weak).
struct CellBudget {
  int share = 0;
  std::vector<char> weak;
  bool any_weak = false;
};

CellBudget BudgetCells(const DetectionFrame& f, const std::vector<Level>& levels) {
  const FeatureExtractorOptions& o = f.o;
  const int n_cells = f.n_cells();
  std::vector<int> strong(static_cast<size_t>(n_cells), 0);
  for (const Level& lv : levels)
    for (const Corner& c : lv.corners) ++strong[static_cast<size_t>(c.cell)];
  std::vector<char> usable(static_cast<size_t>(n_cells), 0);
  int n_usable = 0;
  for (int cy = 0; cy < o.grid_rows; ++cy)
    for (int cx = 0; cx < o.grid_cols; ++cx) {
      const int x0 = cx * f.w / o.grid_cols, x1 = (cx + 1) * f.w / o.grid_cols;
      const int y0 = cy * f.h / o.grid_rows, y1 = (cy + 1) * f.h / o.grid_rows;
      if (x1 > x0 && y1 > y0 && cv::countNonZero(f.mask(cv::Rect(x0, y0, x1 - x0, y1 - y0))) > 0) {
        usable[static_cast<size_t>(cy * o.grid_cols + cx)] = 1;
        ++n_usable;
      }
    }
  CellBudget b;
  b.share = n_usable > 0 ? std::max(1, o.n_features / n_usable) : 0;
  b.weak.assign(static_cast<size_t>(n_cells), 0);
  for (int c = 0; c < n_cells; ++c) {
    b.weak[c] = usable[c] && strong[c] < b.share && o.min_fast_threshold < o.fast_threshold;
    b.any_weak = b.any_weak || b.weak[c];
  }
  return b;
}

// Weak cells: their corners again at min_fast_threshold, FAST over each run
// of adjacent weak cells in a grid row (the same corners and scores as one
// low-threshold pass over the whole level, at the cost of the weak area).
void RedetectWeakCells(const DetectionFrame& f, const std::vector<char>& weak, Level* level) {
  const FeatureExtractorOptions& o = f.o;
  Level& lv = *level;
  auto& cs = lv.corners;
  cs.erase(std::remove_if(cs.begin(), cs.end(), [&](const Corner& c) { return weak[c.cell]; }), cs.end());
  for (int cy = 0; cy < o.grid_rows; ++cy)
    for (int cx0 = 0; cx0 < o.grid_cols;) {
      if (!weak[cy * o.grid_cols + cx0]) {
        ++cx0;
        continue;
      }
      int cx1 = cx0;
      while (cx1 < o.grid_cols && weak[cy * o.grid_cols + cx1]) ++cx1;
      // Level pixels that can fall in cells [cx0, cx1) of row cy, with a margin.
      const int xa = static_cast<int>(std::floor(double(cx0) * f.w / o.grid_cols / lv.scale)) - 2;
      const int xb = static_cast<int>(std::ceil(double(cx1) * f.w / o.grid_cols / lv.scale)) + 2;
      const int ya = static_cast<int>(std::floor(double(cy) * f.h / o.grid_rows / lv.scale)) - 2;
      const int yb = static_cast<int>(std::ceil(double(cy + 1) * f.h / o.grid_rows / lv.scale)) + 2;
      Detect(
          f, lv, cv::Rect(xa, ya, xb - xa, yb - ya), o.min_fast_threshold,
          [&](int c) { return c / o.grid_cols == cy && c % o.grid_cols >= cx0 && c % o.grid_cols < cx1; },
          &cs);
      cx0 = cx1;
    }
}

// Per cell of one level: the best by FAST score (the level's part of the
// cell's share, oversampled), then their Harris responses.
void KeepBestPerCell(const DetectionFrame& f, int share, int l, Level* level) {
  const FeatureExtractorOptions& o = f.o;
  Level& lv = *level;
  const double fr = 1.0 / o.scale_factor;
  const double level0_part = (1 - fr) / (1 - std::pow(fr, o.n_levels));
  const int cap =
      std::max(1, static_cast<int>(std::ceil(o.oversample * share * level0_part * std::pow(fr, l))));
  std::vector<std::vector<Corner>> by_cell(static_cast<size_t>(f.n_cells()));
  for (const Corner& c : lv.corners) by_cell[static_cast<size_t>(c.cell)].push_back(c);
  for (auto& v : by_cell) {
    if (static_cast<int>(v.size()) > cap) {
      std::partial_sort(v.begin(), v.begin() + cap, v.end(), FastBetter);
      v.resize(static_cast<size_t>(cap));
    }
    for (Corner& c : v) {
      c.harris = HarrisResponse(lv, c.x, c.y);
      lv.kept.push_back(c);
    }
  }
  lv.corners = {};
}

// Round-robin over cells, strongest first within each cell, up to
// n_features. class_id carries the level pixel to the descriptor pass.
std::vector<cv::KeyPoint> ChooseRoundRobin(const DetectionFrame& f, const std::vector<Level>& levels) {
  const int n_features = f.o.n_features;
  std::vector<std::vector<cv::KeyPoint>> per_cell(static_cast<size_t>(f.n_cells()));
  for (size_t l = 0; l < levels.size(); ++l)
    for (const Corner& c : levels[l].kept) {
      const Level& lv = levels[l];
      per_cell[static_cast<size_t>(c.cell)].emplace_back(lv.ToImage(c.x, c.y), kEdge * lv.scale, -1.f,
                                                         c.harris, static_cast<int>(l), c.y * lv.w + c.x);
    }
  size_t max_len = 0;
  for (auto& v : per_cell) {
    std::sort(v.begin(), v.end(), Stronger);
    max_len = std::max(max_len, v.size());
  }
  std::vector<cv::KeyPoint> chosen;
  chosen.reserve(static_cast<size_t>(n_features));
  for (size_t rank = 0; rank < max_len && chosen.size() < static_cast<size_t>(n_features); ++rank) {
    std::vector<cv::KeyPoint> round;
    for (const auto& v : per_cell)
      if (rank < v.size()) round.push_back(v[rank]);
    const size_t room = static_cast<size_t>(n_features) - chosen.size();
    if (round.size() > room) {
      std::sort(round.begin(), round.end(), Stronger);
      round.resize(room);
    }
    chosen.insert(chosen.end(), round.begin(), round.end());
  }
  return chosen;
}

// Orientation and ORB descriptors of level l's chosen keypoints (indices
// idx into chosen), on the padded level image, into descriptors' rows idx.
void DescribeLevel(const FeatureExtractorOptions& o, const Level& lv, int l, const std::vector<int>& idx,
                   std::vector<cv::KeyPoint>* chosen, cv::Mat* descriptors) {
  if (idx.empty()) return;
  std::vector<cv::KeyPoint> kps;
  kps.reserve(idx.size());
  for (int i : idx) {
    cv::KeyPoint& kp = (*chosen)[static_cast<size_t>(i)];
    const int x = kp.class_id % lv.w, y = kp.class_id / lv.w;
    kp.angle = Orientation(lv, x, y);
    kps.emplace_back(static_cast<float>(x + kPad), static_cast<float>(y), static_cast<float>(kEdge), kp.angle,
                     kp.response, 0);
  }
  auto orb = cv::ORB::create(static_cast<int>(kps.size()), static_cast<float>(o.scale_factor), 1, kEdge, 0, 2,
                             cv::ORB::HARRIS_SCORE, kEdge, o.fast_threshold);
  cv::Mat desc;
  orb->compute(lv.padded, kps, desc);
  HDPV_CHECK(desc.rows == static_cast<int>(idx.size()), "ORB returned " << desc.rows << " descriptors for "
                                                                        << idx.size()
                                                                        << " keypoints at level " << l);
  for (size_t j = 0; j < idx.size(); ++j) {
    HDPV_CHECK(kps[j].pt.x == (*chosen)[static_cast<size_t>(idx[j])].class_id % lv.w + kPad,
               "ORB reordered the keypoints");
    desc.row(static_cast<int>(j)).copyTo(descriptors->row(idx[j]));
  }
}

}  // namespace

FrameFeatures FeatureExtractor::Extract(const cv::Mat& image) const {
  HDPV_CHECK(!image.empty() && (image.type() == CV_8UC3 || image.type() == CV_8UC1),
             "image must be CV_8UC3 (BGR) or CV_8UC1");
  const Options& o = options_;
  const int w = image.cols, h = image.rows;
  const int n_levels = o.n_levels;
  FrameFeatures out;
  out.camera = geometry::EquirectCamera(w, h);
  out.level_scale.resize(static_cast<size_t>(n_levels));
  for (int l = 0; l < n_levels; ++l) out.level_scale[l] = static_cast<float>(std::pow(o.scale_factor, l));

  thread_local cv::Mat gray_buf;  // reused between frames of one thread
  cv::Mat gray;
  if (image.channels() == 3) {
    cv::cvtColor(image, gray_buf, cv::COLOR_BGR2GRAY);
    gray = gray_buf;
  } else {
    gray = image;
  }
  DetectionFrame f{o, w, h, Mask(w, h), cv::Mat(), 0.0};
  // Distance to the sky: a corner at level l must be further than
  // margin * scale^l (level-0 px) from it.
  f.sky_margin = o.sky.margin_px * w / 1024.0;
  if (o.sky.enabled && o.sky.margin_px > 0 && image.type() == CV_8UC3)
    f.sky_dist =
        SkyDistance(SkyMask(image, gray, o.sky), f.sky_margin * std::pow(o.scale_factor, n_levels - 1));

  std::vector<Level> levels = BuildPyramid(f, gray, out.level_scale);
  // First pass at fast_threshold over the usable rows of every level.
  ForLevels(n_levels, o.parallel, [&](int l) {
    Level& lv = levels[l];
    if (lv.padded.empty()) return;
    Detect(
        f, lv, cv::Rect(-kPad, 0, lv.w + 2 * kPad, lv.h), o.fast_threshold, [](int) { return true; },
        &lv.corners);
  });
  const CellBudget budget = BudgetCells(f, levels);
  if (budget.any_weak) {
    ForLevels(n_levels, o.parallel, [&](int l) {
      if (!levels[l].padded.empty()) RedetectWeakCells(f, budget.weak, &levels[l]);
    });
  }
  ForLevels(n_levels, o.parallel, [&](int l) { KeepBestPerCell(f, budget.share, l, &levels[l]); });
  std::vector<cv::KeyPoint> chosen = ChooseRoundRobin(f, levels);

  std::vector<std::vector<int>> of_level(static_cast<size_t>(n_levels));
  for (size_t i = 0; i < chosen.size(); ++i)
    of_level[static_cast<size_t>(chosen[i].octave)].push_back(static_cast<int>(i));
  out.descriptors.create(static_cast<int>(chosen.size()), 32, CV_8U);
  ForLevels(n_levels, o.parallel, [&](int l) {
    DescribeLevel(o, levels[l], l, of_level[static_cast<size_t>(l)], &chosen, &out.descriptors);
  });
  for (auto& kp : chosen) kp.class_id = -1;
  out.keypoints = std::move(chosen);
  out.uv.reserve(out.keypoints.size());
  out.bearings.reserve(out.keypoints.size());
  for (const auto& kp : out.keypoints) {
    Eigen::Vector2d uv = geometry::EquirectCamera::FromImage(kp.pt.x, kp.pt.y);
    if (uv.x() >= w) uv.x() -= w;
    if (uv.x() < 0) uv.x() += w;
    out.uv.push_back(uv);
    out.bearings.push_back(out.camera.Unproject(uv));
  }
  return out;
}

std::vector<std::int8_t> Octaves(const std::vector<cv::KeyPoint>& keypoints) {
  std::vector<std::int8_t> out;
  out.reserve(keypoints.size());
  for (const cv::KeyPoint& k : keypoints) {
    HDPV_CHECK(k.octave >= 0 && k.octave <= 127, "keypoint octave " << k.octave << " outside [0, 127]");
    out.push_back(static_cast<std::int8_t>(k.octave));
  }
  return out;
}

}  // namespace hdpv::features
