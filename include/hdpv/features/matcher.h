#pragma once
// Binary-descriptor matching for tracking and mapping: Hamming distance, a
// seam-aware spatial index of a frame's features, a windowed matcher around
// predicted positions and a brute-force matcher, both with a ratio test, and
// the ORB-SLAM orientation-consistency histogram.
#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "hdpv/core/config.h"
#include "hdpv/features/feature_extractor.h"

namespace hdpv::features {

// Hamming distance of two 32-byte ORB descriptors.
int HammingDistance(const std::uint8_t* a, const std::uint8_t* b);
inline int HammingDistance(const cv::Mat& a, int row_a, const cv::Mat& b, int row_b) {
  return HammingDistance(a.ptr<std::uint8_t>(row_a), b.ptr<std::uint8_t>(row_b));
}

// Config section "matching" (or a sub-section per use).
struct MatchOptions {
  int max_distance = 50;          // accept only Hamming distances <= this (ORB-SLAM TH_LOW 50, TH_HIGH 100)
  double ratio = 0.8;             // best < ratio * second best; 1 = no ratio test
  bool check_orientation = true;  // keep the matches in the 3 dominant rotation bins
  int orientation_bins = 30;      // bins over 360 degrees

  template <class V>
  void VisitFields(V& v) {
    v.Field("max_distance", max_distance, "max Hamming distance of a match (0..256)");
    v.Field("ratio", ratio, "ratio test: best < ratio * second best; 1 = off");
    v.Field("check_orientation", check_orientation, "reject matches outside the 3 dominant rotation bins");
    v.Field("orientation_bins", orientation_bins, "rotation histogram bins over 360 degrees");
  }
  void Check() const;
};

struct Match {
  int query = -1;     // index into the queries (windowed) or query descriptor row (brute force)
  int train = -1;     // feature index in the train frame
  int distance = 0;   // Hamming
};

// Feature indices of a frame bucketed by position, for radius searches.
class FeatureGrid {
 public:
  explicit FeatureGrid(const FrameFeatures& frame, int cell_px = 16);
  // The same over any frame-like storage (a keyframe): the camera is
  // referenced and must outlive the grid; uv and octaves are held.
  FeatureGrid(const geometry::EquirectCamera& camera, std::vector<Eigen::Vector2d> uv,
              std::vector<std::int8_t> octaves, int cell_px = 16);
  // Features within radius_px of uv (horizontal distance wraps across the
  // seam), with level in [min_level, max_level] (-1: no bound), ascending index.
  std::vector<int> InRadius(const Eigen::Vector2d& uv, double radius_px, int min_level = -1,
                            int max_level = -1) const;

 private:
  const geometry::EquirectCamera* camera_;
  std::vector<Eigen::Vector2d> uv_;
  std::vector<std::int8_t> octaves_;
  int cell_px_, cols_, rows_;
  std::vector<std::vector<int>> cells_;
};

// A feature (or map point) to look for near a predicted position.
struct WindowQuery {
  Eigen::Vector2d uv;        // predicted position in the train frame (EquirectCamera coordinates)
  double radius_px = 10;     // search radius
  int descriptor_row = 0;    // row of the query descriptor matrix
  float angle_deg = -1;      // keypoint angle, for the orientation check; < 0 = not checked
  int min_level = -1, max_level = -1;  // allowed train levels; -1 = no bound
};

// Each query gets at most one train feature and each train feature at most
// one query (the smaller distance wins; ties: the earlier query). Sorted by query.
std::vector<Match> MatchInWindow(const cv::Mat& query_descriptors,
                                 const std::vector<WindowQuery>& queries,
                                 const FrameFeatures& train, const FeatureGrid& train_grid,
                                 const MatchOptions& options);

// Every query row against every train row (cv::BFMatcher, Hamming, k = 2);
// the same ratio test, distance bound and one-to-one rule; no orientation
// check unless both angle lists are given (one angle per row).
std::vector<Match> MatchBruteForce(const cv::Mat& query_descriptors, const cv::Mat& train_descriptors,
                                   const MatchOptions& options,
                                   const std::vector<float>& query_angles = {},
                                   const std::vector<float>& train_angles = {});

// The ORB-SLAM rotation-consistency filter: histogram of (train - query)
// angle differences; keeps matches in the largest bin and in the second and
// third largest when they hold at least 10% of the largest. Entries whose
// query angle is < 0 are kept unconditionally.
std::vector<Match> FilterByOrientation(const std::vector<Match>& matches,
                                       const std::vector<float>& query_angles,
                                       const std::vector<float>& train_angles, int bins);

}  // namespace hdpv::features
