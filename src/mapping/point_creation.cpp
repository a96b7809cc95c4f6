#include "hdpv/mapping/point_creation.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/core/utility.hpp>

#include "hdpv/core/error.h"
#include "hdpv/features/matcher.h"

namespace hdpv::mapping {

void PointCreationOptions::Check() const {
  core::CheckOption(max_depth_range_m > 0, "max_depth_range_m", "must be > 0");
  core::CheckOption(num_neighbours >= 1, "num_neighbours", "must be >= 1");
  core::CheckOption(max_hamming > 0 && max_hamming <= 256, "max_hamming", "must be in (0, 256]");
  core::CheckOption(ratio > 0 && ratio <= 1, "ratio", "must be in (0, 1]");
  core::CheckOption(max_epipolar_sigmas > 0, "max_epipolar_sigmas", "must be > 0");
  core::CheckOption(min_baseline_m >= 0, "min_baseline_m", "must be >= 0");
  core::CheckSection("triangulation", triangulation);
}

double EpipolarPlaneSine(const geometry::Rigid3d& cam2_from_cam1, const Eigen::Vector3d& b1,
                         const Eigen::Vector3d& b2) {
  const Eigen::Vector3d n = cam2_from_cam1.translation.cross(cam2_from_cam1.rotation * b1);
  const double nn = n.norm();
  if (!(nn > 0)) return 1.0;  // b1 along the baseline: no plane
  return std::abs(n.dot(b2)) / nn;
}

std::vector<LandmarkId> CreateLandmarksFromDepth(Map& map, KeyframeId kf_id,
                                                 const PointCreationOptions& options) {
  std::vector<LandmarkId> created;
  const Keyframe& kf = map.keyframe(kf_id);
  const geometry::Rigid3d world_from_cam = kf.WorldFromCam();
  for (int i = 0; i < kf.NumFeatures(); ++i) {
    const double d = kf.Range(i);
    if (kf.landmarks[i].Valid() || !(d > 0) || d > options.max_depth_range_m) continue;
    Landmark lm;
    lm.p_in_world = world_from_cam * (kf.Bearing(i) * d);
    lm.descriptor = kf.descriptors.row(i).clone();
    lm.origin = LandmarkOrigin::kDepth;
    lm.created_by = kf_id;
    lm.creation_range_m = d;
    lm.last_depth_frame = kf.frame;
    lm.last_depth_range_m = d;
    const LandmarkId id = map.AddLandmark(std::move(lm));
    map.AddObservation(id, kf_id, i);
    map.UpdateNormalAndDistance(id);
    created.push_back(id);
  }
  return created;
}

std::vector<LandmarkId> CreateLandmarksByTriangulation(Map& map, KeyframeId kf_id,
                                                       const PointCreationOptions& options) {
  std::vector<LandmarkId> created;
  std::vector<KeyframeId> neighbours = map.BestCovisible(kf_id, options.num_neighbours);
  if (neighbours.empty()) {
    // No shared landmarks yet: fall back to the nearest keyframe by centre distance.
    const Eigen::Vector3d c = map.keyframe(kf_id).CentreInWorld();
    double best = std::numeric_limits<double>::infinity();
    KeyframeId nearest;
    for (const auto& [id, other] : map.keyframes()) {
      if (id == kf_id) continue;
      const double d = (other.CentreInWorld() - c).norm();
      if (d < best) {
        best = d;
        nearest = id;
      }
    }
    if (nearest.Valid()) neighbours.push_back(nearest);
  }

  for (KeyframeId nb_id : neighbours) {
    const Keyframe& kf = map.keyframe(kf_id);
    const Keyframe& nb = map.keyframe(nb_id);
    const geometry::Rigid3d nb_from_kf = nb.cam_from_world * kf.WorldFromCam();
    if (nb_from_kf.translation.norm() < options.min_baseline_m) continue;

    // Precomputed per feature: sigmas, and for kf features the normal of
    // their epipolar plane in the neighbour's frame, so the test inside the
    // O(N^2) loop is one dot product (EpipolarPlaneSine, unrolled).
    std::vector<int> free_nb;
    std::vector<double> sigma_nb(nb.NumFeatures());
    for (int j = 0; j < nb.NumFeatures(); ++j) {
      if (!nb.landmarks[j].Valid()) free_nb.push_back(j);
      sigma_nb[j] = map.BearingSigma(nb, j);
    }
    // Best neighbour feature per kf feature, in parallel (each i is
    // independent); the one-to-one resolution below runs in i order, so the
    // result is the sequential one whatever the thread count.
    std::vector<int> best_of(kf.NumFeatures(), -1), best_dist(kf.NumFeatures(), 0);
    cv::parallel_for_(cv::Range(0, kf.NumFeatures()), [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i) {
        if (kf.landmarks[i].Valid()) continue;
        if (kf.ranges[i] > 0 && !options.triangulate_features_with_range) continue;
        const double s1 = map.BearingSigma(kf, i);
        const Eigen::Vector3d n = nb_from_kf.translation.cross(nb_from_kf.rotation * kf.Bearing(i));
        const double nn = n.norm();
        if (!(nn > 0)) continue;  // along the baseline: no epipolar plane
        const Eigen::Vector3d unit_n = n / nn;
        const std::uint8_t* d1 = kf.descriptors.ptr<std::uint8_t>(i);
        int best = std::numeric_limits<int>::max(), second = best, best_j = -1;
        for (int j : free_nb) {
          const double s2 = sigma_nb[j];
          if (std::abs(unit_n.dot(nb.Bearing(j))) > options.max_epipolar_sigmas * std::sqrt(s1 * s1 + s2 * s2)) {
            continue;
          }
          const int d = features::HammingDistance(d1, nb.descriptors.ptr<std::uint8_t>(j));
          if (d < best) {
            second = best;
            best = d;
            best_j = j;
          } else if (d < second) {
            second = d;
          }
        }
        if (best_j < 0 || best > options.max_hamming) continue;
        if (second != std::numeric_limits<int>::max() && best > options.ratio * second) continue;
        best_of[i] = best_j;
        best_dist[i] = best;
      }
    });
    std::vector<int> match_of_nb(nb.NumFeatures(), -1);
    std::vector<int> dist_of_nb(nb.NumFeatures(), std::numeric_limits<int>::max());
    for (int i = 0; i < kf.NumFeatures(); ++i) {
      const int j = best_of[i];
      // Keep the closest kf feature per neighbour feature (one-to-one).
      if (j >= 0 && best_dist[i] < dist_of_nb[j]) {
        dist_of_nb[j] = best_dist[i];
        match_of_nb[j] = i;
      }
    }

    for (int j = 0; j < nb.NumFeatures(); ++j) {
      const int i = match_of_nb[j];
      if (i < 0) continue;
      const Keyframe& k = map.keyframe(kf_id);
      const Keyframe& n = map.keyframe(nb_id);
      const std::vector<optim::BearingView> views = {
          {k.cam_from_world, k.Bearing(i), map.BearingSigma(k, i)},
          {n.cam_from_world, n.Bearing(j), map.BearingSigma(n, j)}};
      const auto p = optim::TriangulateBearings(views, options.triangulation);
      if (!p) continue;
      Landmark lm;
      lm.p_in_world = *p;
      lm.descriptor = k.descriptors.row(i).clone();
      lm.origin = LandmarkOrigin::kTriangulation;
      lm.created_by = kf_id;
      lm.creation_range_m = (*p - k.CentreInWorld()).norm();
      const LandmarkId id = map.AddLandmark(std::move(lm));
      map.AddObservation(id, kf_id, i);
      map.AddObservation(id, nb_id, j);
      map.UpdateDescriptor(id);
      map.UpdateNormalAndDistance(id);
      created.push_back(id);
    }
  }
  return created;
}

}  // namespace hdpv::mapping
