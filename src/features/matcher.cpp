#include "hdpv/features/matcher.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/features2d.hpp>

namespace hdpv::features {

int HammingDistance(const std::uint8_t* a, const std::uint8_t* b) {
  int d = 0;
  for (int i = 0; i < 32; i += 8) {
    std::uint64_t x, y;
    std::memcpy(&x, a + i, 8);
    std::memcpy(&y, b + i, 8);
    d += __builtin_popcountll(x ^ y);
  }
  return d;
}

void MatchOptions::Check() const {
  core::CheckOption(max_distance >= 0 && max_distance <= 256, "max_distance", "must be in [0, 256]");
  core::CheckOption(ratio > 0 && ratio <= 1, "ratio", "must be in (0, 1]");
  core::CheckOption(orientation_bins >= 1 && orientation_bins <= 360, "orientation_bins",
                    "must be in [1, 360]");
}

FeatureGrid::FeatureGrid(const FrameFeatures& frame, int cell_px)
    : FeatureGrid(frame.camera, frame.uv, Octaves(frame.keypoints), cell_px) {}

FeatureGrid::FeatureGrid(const geometry::EquirectCamera& camera, std::vector<Eigen::Vector2d> uv_in,
                         std::vector<std::int8_t> octaves, int cell_px)
    : camera_(&camera), uv_(std::move(uv_in)), octaves_(std::move(octaves)), cell_px_(cell_px) {
  const std::vector<Eigen::Vector2d>& uv = uv_;
  HDPV_CHECK(cell_px > 0, "cell_px must be > 0");
  HDPV_CHECK(uv.size() == octaves_.size(), "uv and octaves differ in size");
  cols_ = std::max(1, (camera.width() + cell_px - 1) / cell_px);
  rows_ = std::max(1, (camera.height() + cell_px - 1) / cell_px);
  cells_.assign(static_cast<size_t>(cols_) * rows_, {});
  for (size_t i = 0; i < uv.size(); ++i) {
    const int cx = std::min(cols_ - 1, camera.Col(uv[i].x()) / cell_px);
    const int cy = std::min(rows_ - 1, camera.Row(uv[i].y()) / cell_px);
    cells_[static_cast<size_t>(cy) * cols_ + cx].push_back(static_cast<int>(i));
  }
}

std::vector<int> FeatureGrid::InRadius(const Eigen::Vector2d& uv, double radius, int min_level,
                                       int max_level) const {
  std::vector<int> out;
  const auto& cam = *camera_;
  if (!(radius >= 0) || !std::isfinite(uv.x()) || !std::isfinite(uv.y())) return out;
  const double r2 = radius * radius;
  const int cy0 = std::max(0, static_cast<int>(std::floor((uv.y() - radius) / cell_px_)));
  const int cy1 = std::min(rows_ - 1, static_cast<int>(std::floor((uv.y() + radius) / cell_px_)));
  // Columns wrap: visit each cell column at most once.
  const int span = static_cast<int>(std::floor((uv.x() + radius) / cell_px_)) -
                   static_cast<int>(std::floor((uv.x() - radius) / cell_px_)) + 1;
  const int ncols = std::min(cols_, span);
  const int cx_start = static_cast<int>(std::floor((uv.x() - radius) / cell_px_));
  for (int cy = cy0; cy <= cy1; ++cy) {
    for (int k = 0; k < ncols; ++k) {
      const int cx = ((cx_start + k) % cols_ + cols_) % cols_;
      for (int i : cells_[static_cast<size_t>(cy) * cols_ + cx]) {
        const int level = octaves_[static_cast<size_t>(i)];
        if (min_level >= 0 && level < min_level) continue;
        if (max_level >= 0 && level > max_level) continue;
        const double du = cam.WrapDeltaU(uv_[static_cast<size_t>(i)].x() - uv.x());
        const double dv = uv_[static_cast<size_t>(i)].y() - uv.y();
        if (du * du + dv * dv <= r2) out.push_back(i);
      }
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

namespace {

// One-to-one: a train feature claimed twice keeps the smaller distance
// (ties: the earlier query). Input sorted by query; output too.
std::vector<Match> UniqueByTrain(const std::vector<Match>& in, int n_train) {
  std::vector<int> owner(static_cast<size_t>(n_train), -1);
  for (size_t k = 0; k < in.size(); ++k) {
    int& o = owner[static_cast<size_t>(in[k].train)];
    if (o < 0 || in[k].distance < in[static_cast<size_t>(o)].distance) o = static_cast<int>(k);
  }
  std::vector<Match> out;
  for (size_t k = 0; k < in.size(); ++k)
    if (owner[static_cast<size_t>(in[k].train)] == static_cast<int>(k)) out.push_back(in[k]);
  return out;
}

}  // namespace

std::vector<Match> FilterByOrientation(const std::vector<Match>& matches,
                                       const std::vector<float>& query_angles,
                                       const std::vector<float>& train_angles, int bins) {
  HDPV_CHECK(bins >= 1, "bins must be >= 1");
  std::vector<int> bin_of(matches.size(), -1);
  std::vector<int> hist(static_cast<size_t>(bins), 0);
  for (size_t k = 0; k < matches.size(); ++k) {
    const float qa = query_angles[static_cast<size_t>(matches[k].query)];
    const float ta = train_angles[static_cast<size_t>(matches[k].train)];
    if (qa < 0 || ta < 0) continue;
    double rot = std::fmod(static_cast<double>(ta) - qa, 360.0);
    if (rot < 0) rot += 360.0;
    const int b = std::min(bins - 1, static_cast<int>(rot * bins / 360.0));
    bin_of[k] = b;
    ++hist[static_cast<size_t>(b)];
  }
  // The three largest bins (ties: lower bin); 2nd and 3rd only if >= 10% of the first.
  std::vector<int> order(static_cast<size_t>(bins));
  for (int b = 0; b < bins; ++b) order[static_cast<size_t>(b)] = b;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return hist[a] > hist[b]; });
  std::vector<char> keep(static_cast<size_t>(bins), 0);
  const int top = hist[static_cast<size_t>(order[0])];
  for (int i = 0; i < std::min(3, bins); ++i) {
    const int c = hist[static_cast<size_t>(order[static_cast<size_t>(i)])];
    if (c > 0 && (i == 0 || c >= 0.1 * top)) keep[static_cast<size_t>(order[static_cast<size_t>(i)])] = 1;
  }
  std::vector<Match> out;
  for (size_t k = 0; k < matches.size(); ++k)
    if (bin_of[k] < 0 || keep[static_cast<size_t>(bin_of[k])]) out.push_back(matches[k]);
  return out;
}

std::vector<Match> MatchInWindow(const cv::Mat& query_descriptors,
                                 const std::vector<WindowQuery>& queries,
                                 const FrameFeatures& train, const FeatureGrid& grid,
                                 const MatchOptions& options) {
  options.Check();
  HDPV_CHECK(query_descriptors.empty() || (query_descriptors.type() == CV_8U && query_descriptors.cols == 32),
             "query descriptors must be N x 32 CV_8U");
  std::vector<Match> raw;
  for (size_t q = 0; q < queries.size(); ++q) {
    const WindowQuery& wq = queries[q];
    HDPV_CHECK(wq.descriptor_row >= 0 && wq.descriptor_row < query_descriptors.rows,
               "query " << q << ": descriptor row " << wq.descriptor_row << " out of range");
    const std::uint8_t* d = query_descriptors.ptr<std::uint8_t>(wq.descriptor_row);
    int best = 257, second = 257, best_i = -1;
    for (int i : grid.InRadius(wq.uv, wq.radius_px, wq.min_level, wq.max_level)) {
      const int dist = HammingDistance(d, train.descriptors.ptr<std::uint8_t>(i));
      if (dist < best) {
        second = best;
        best = dist;
        best_i = i;
      } else if (dist < second) {
        second = dist;
      }
    }
    if (best_i < 0 || best > options.max_distance) continue;
    if (options.ratio < 1 && second <= 256 && best >= options.ratio * second) continue;
    raw.push_back({static_cast<int>(q), best_i, best});
  }
  std::vector<Match> out = UniqueByTrain(raw, static_cast<int>(train.size()));
  if (options.check_orientation) {
    std::vector<float> qa(queries.size()), ta(train.size());
    for (size_t q = 0; q < queries.size(); ++q) qa[q] = queries[q].angle_deg;
    for (size_t i = 0; i < train.size(); ++i) ta[i] = train.keypoints[i].angle;
    out = FilterByOrientation(out, qa, ta, options.orientation_bins);
  }
  return out;
}

std::vector<Match> MatchBruteForce(const cv::Mat& query_descriptors, const cv::Mat& train_descriptors,
                                   const MatchOptions& options, const std::vector<float>& query_angles,
                                   const std::vector<float>& train_angles) {
  options.Check();
  std::vector<Match> raw;
  if (query_descriptors.empty() || train_descriptors.empty()) return raw;
  cv::BFMatcher bf(cv::NORM_HAMMING, false);
  std::vector<std::vector<cv::DMatch>> knn;
  bf.knnMatch(query_descriptors, train_descriptors, knn, 2);
  for (const auto& m : knn) {
    if (m.empty()) continue;
    const int best = static_cast<int>(m[0].distance);
    if (best > options.max_distance) continue;
    if (options.ratio < 1 && m.size() > 1 && best >= options.ratio * m[1].distance) continue;
    raw.push_back({m[0].queryIdx, m[0].trainIdx, best});
  }
  std::sort(raw.begin(), raw.end(), [](const Match& a, const Match& b) { return a.query < b.query; });
  std::vector<Match> out = UniqueByTrain(raw, train_descriptors.rows);
  if (options.check_orientation && !query_angles.empty() && !train_angles.empty()) {
    HDPV_CHECK(static_cast<int>(query_angles.size()) == query_descriptors.rows &&
                   static_cast<int>(train_angles.size()) == train_descriptors.rows,
               "one angle per descriptor row");
    out = FilterByOrientation(out, query_angles, train_angles, options.orientation_bins);
  }
  return out;
}

}  // namespace hdpv::features
