#include "hdpv/tracking/relocaliser.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <random>

#include "hdpv/core/logging.h"
#include "hdpv/core/ransac.h"
#include "hdpv/features/matcher.h"
#include "hdpv/optim/pose_optimizer.h"

namespace hdpv::tracking {

void RelocalisationOptions::Check() const {
  using core::CheckOption;
  CheckOption(max_lost_frames >= 0, "max_lost_frames", "must be >= 0");
  CheckOption(rejoin_frames >= 0, "rejoin_frames", "must be >= 0");
  CheckOption(covisible_candidates >= 0, "covisible_candidates", "must be >= 0");
  CheckOption(place_candidates >= 0, "place_candidates", "must be >= 0");
  CheckOption(max_hamming > 0 && max_hamming <= 256, "max_hamming", "must be in (0, 256]");
  CheckOption(ratio > 0 && ratio <= 1, "ratio", "must be in (0, 1]");
  CheckOption(min_matches >= 4, "min_matches", "must be >= 4");
  CheckOption(ransac_iterations >= 1, "ransac_iterations", "must be >= 1");
  CheckOption(inlier_px > 0, "inlier_px", "must be > 0");
  CheckOption(min_ransac_inliers >= 4, "min_ransac_inliers", "must be >= 4");
  CheckOption(min_inliers >= 1, "min_inliers", "must be >= 1");
  CheckOption(bootstrap_min_inliers == 0 || bootstrap_min_inliers >= 6, "bootstrap_min_inliers",
              "must be 0 (off) or >= 6");
  CheckOption(two_view_min_inliers == 0 || two_view_min_inliers >= 8, "two_view_min_inliers",
              "must be 0 (off) or >= 8");
  CheckOption(two_view_ransac_iterations >= 1, "two_view_ransac_iterations", "must be >= 1");
  CheckOption(two_view_min_depth_points >= 1, "two_view_min_depth_points", "must be >= 1");
  CheckOption(two_view_min_parallax_deg >= 0 && two_view_min_parallax_deg < 90, "two_view_min_parallax_deg",
              "must be in [0, 90)");
  CheckOption(two_view_max_scale_spread > 0, "two_view_max_scale_spread", "must be > 0");
}

namespace {

// The up to four cam_from_world solutions of one minimal sample. The three
// bearings are turned so that their mean is the virtual camera's optical
// axis; a sample spread over more than a hemisphere around it is refused.
std::vector<geometry::Rigid3d> SolveMinimal(const Eigen::Vector3d* b, const Eigen::Vector3d* p) {
  std::vector<geometry::Rigid3d> out;
  const Eigen::Vector3d axis = (b[0] + b[1] + b[2]).normalized();
  if (!axis.allFinite()) return out;
  const Eigen::Quaterniond virt_from_cam = Eigen::Quaterniond::FromTwoVectors(axis, Eigen::Vector3d::UnitZ());
  std::vector<cv::Point3d> object(3);
  std::vector<cv::Point2d> image(3);
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d q = virt_from_cam * b[k];
    if (q.z() < 0.2) return out;  // > 78 deg from the axis: the pinhole's plane is unreliable
    image[k] = cv::Point2d(q.x() / q.z(), q.y() / q.z());
    object[k] = cv::Point3d(p[k].x(), p[k].y(), p[k].z());
  }
  std::vector<cv::Mat> rvecs, tvecs;
  const int n = cv::solveP3P(object, image, cv::Mat::eye(3, 3, CV_64F), cv::noArray(), rvecs, tvecs,
                             cv::SOLVEPNP_AP3P);
  const Eigen::Quaterniond cam_from_virt = virt_from_cam.conjugate();
  for (int s = 0; s < n; ++s) {
    cv::Mat r;
    cv::Rodrigues(rvecs[static_cast<size_t>(s)], r);
    Eigen::Matrix3d rot;
    Eigen::Vector3d t;
    cv::cv2eigen(r, rot);
    cv::cv2eigen(tvecs[static_cast<size_t>(s)], t);
    if (!rot.allFinite() || !t.allFinite()) continue;
    out.emplace_back(cam_from_virt * Eigen::Quaterniond(rot).normalized(), cam_from_virt * t);
  }
  return out;
}

int CountInliers(const geometry::Rigid3d& cam_from_world, const std::vector<Eigen::Vector3d>& bearings,
                 const std::vector<Eigen::Vector3d>& p_in_world, double cos_threshold, std::vector<char>* inliers) {
  int n = 0;
  inliers->assign(bearings.size(), 0);
  for (size_t i = 0; i < bearings.size(); ++i) {
    const Eigen::Vector3d d = cam_from_world * p_in_world[i];
    const double norm = d.norm();
    if (norm <= 1e-9) continue;
    if (d.dot(bearings[i]) >= cos_threshold * norm) {
      (*inliers)[i] = 1;
      ++n;
    }
  }
  return n;
}

}  // namespace

AbsolutePoseResult EstimateAbsolutePoseRansac(const std::vector<Eigen::Vector3d>& bearings,
                                              const std::vector<Eigen::Vector3d>& p_in_world,
                                              double inlier_angle_rad, int max_iterations, int min_inliers,
                                              std::uint64_t seed) {
  HDPV_CHECK(bearings.size() == p_in_world.size(), "one world point per bearing");
  HDPV_CHECK(inlier_angle_rad > 0 && max_iterations >= 1, "bad RANSAC settings");
  AbsolutePoseResult best;
  const size_t n = bearings.size();
  if (n < 3) return best;
  const double cos_threshold = std::cos(inlier_angle_rad);
  std::mt19937_64 rng(seed);
  std::vector<char> inliers;
  int needed = max_iterations;
  for (int it = 0; it < needed; ++it) {
    ++best.iterations;
    const std::array<size_t, 3> idx = core::DrawTriple(rng, n);
    const Eigen::Vector3d b[3] = {bearings[idx[0]], bearings[idx[1]], bearings[idx[2]]};
    const Eigen::Vector3d p[3] = {p_in_world[idx[0]], p_in_world[idx[1]], p_in_world[idx[2]]};
    for (const geometry::Rigid3d& pose : SolveMinimal(b, p)) {
      const int count = CountInliers(pose, bearings, p_in_world, cos_threshold, &inliers);
      if (count <= best.num_inliers) continue;
      best.num_inliers = count;
      best.cam_from_world = pose;
      best.inliers = inliers;
      // Samples for a 0.999 chance of one all-inlier sample at this ratio.
      needed = core::TripleSamplesNeeded(count, static_cast<int>(n), 1e-3, it + 1, max_iterations);
    }
  }
  if (best.num_inliers < min_inliers) return best;
  // A minimal sample's pose carries its three bearings' noise (tenths of a
  // degree); the pose optimiser over the inliers removes it. Its chi2 gate
  // (2 dof, 95 %) at sigma = angle / 2.45 is the RANSAC inlier angle.
  std::vector<optim::PoseObservation> obs;
  for (size_t i = 0; i < n; ++i) {
    if (!best.inliers[i]) continue;
    optim::PoseObservation o;
    o.p_in_world = p_in_world[i];
    o.bearing = bearings[i];
    o.sigma_rad = inlier_angle_rad / 2.45;
    obs.push_back(o);
  }
  optim::PoseOptimizer::Options po;
  po.min_inliers = min_inliers;
  const optim::PoseResult refined = optim::PoseOptimizer(po).Optimize(best.cam_from_world, obs);
  if (refined.ok()) {
    const int count = CountInliers(refined.cam_from_world, bearings, p_in_world, cos_threshold, &inliers);
    if (count >= best.num_inliers) {
      best.cam_from_world = refined.cam_from_world;
      best.num_inliers = count;
      best.inliers = inliers;
    }
  }
  best.ok = true;
  return best;
}

namespace {

// Descriptor matches of the frame with kf's landmarks, and the P3P RANSAC
// pose over them (min_inliers to succeed). *matched receives, per match,
// the frame feature and the landmark.
AbsolutePoseResult PoseFromKeyframe(const mapping::Map& map, const mapping::Keyframe& kf,
                                    const RelocalisationOptions& options, int min_inliers, std::uint64_t seed,
                                    const mapping::Keyframe& frame,
                                    std::vector<std::pair<int, LandmarkId>>* matched) {
  const features::MatchOptions mo = options.DescriptorMatch();
  std::vector<LandmarkId> landmarks;
  cv::Mat train;
  for (const LandmarkId lm : kf.landmarks) {
    const mapping::Landmark* l = lm.Valid() ? map.FindLandmark(lm) : nullptr;
    if (!l || l->descriptor.empty()) continue;
    landmarks.push_back(lm);
    train.push_back(l->descriptor.AsMat());
  }
  matched->clear();
  for (const features::Match& m : features::MatchBruteForce(frame.descriptors, train, mo)) {
    matched->emplace_back(m.query, landmarks[static_cast<size_t>(m.train)]);
  }
  if (static_cast<int>(matched->size()) < options.min_matches) return AbsolutePoseResult();
  std::vector<Eigen::Vector3d> bearings, points;
  for (const auto& [f, lm] : *matched) {
    bearings.push_back(frame.Bearing(f));
    points.push_back(map.landmark(lm).p_in_world);
  }
  const double inlier_rad = options.InlierRad();
  const AbsolutePoseResult pose =
      EstimateAbsolutePoseRansac(bearings, points, inlier_rad, options.ransac_iterations, min_inliers,
                                 seed ^ (0x9E3779B97F4A7C15ull * kf.id.value));
  HDPV_LOG_DEBUG("relocalisation: keyframe {} (frame {}): {} matches, {} RANSAC inliers", kf.id.value,
                 kf.frame.value, matched->size(), pose.num_inliers);
  return pose;
}

}  // namespace

RelocalisationResult Relocalise(mapping::Map* map, const std::vector<KeyframeId>& candidates,
                                const Tracker& tracker, const RelocalisationOptions& options,
                                std::uint64_t seed, int frames_since_keyframe, mapping::Keyframe* frame) {
  RelocalisationResult result;
  const geometry::Rigid3d guess = frame->cam_from_world;
  std::vector<std::pair<int, LandmarkId>> matched;
  for (const KeyframeId id : candidates) {
    const mapping::Keyframe* kf = map->FindKeyframe(id);
    if (!kf) continue;
    ++result.candidates_tried;
    const AbsolutePoseResult pose =
        PoseFromKeyframe(*map, *kf, options, options.min_ransac_inliers, seed, *frame, &matched);
    result.keyframe = id;
    result.matches = static_cast<int>(matched.size());
    result.ransac_inliers = pose.num_inliers;
    result.track = TrackResult();
    if (!pose.ok) continue;
    std::fill(frame->landmarks.begin(), frame->landmarks.end(), LandmarkId());
    frame->cam_from_world = pose.cam_from_world;
    // Track() counts the local map's landmarks visible/found even when the
    // pose is refused below; that is only lost frames' share of the counters.
    const TrackResult tr = tracker.Track(map, id, frames_since_keyframe, frame);
    result.track = tr;
    if (tr.ok && tr.inliers >= options.min_inliers) {
      result.ok = true;
      return result;
    }
  }
  frame->cam_from_world = guess;
  std::fill(frame->landmarks.begin(), frame->landmarks.end(), LandmarkId());
  return result;
}

TrackResult Bootstrap(const mapping::Map& map, KeyframeId kf, const RelocalisationOptions& options,
                      std::uint64_t seed, mapping::Keyframe* frame) {
  TrackResult result;
  const mapping::Keyframe* k = map.FindKeyframe(kf);
  if (!k) return result;
  std::vector<std::pair<int, LandmarkId>> matched;
  const AbsolutePoseResult pose =
      PoseFromKeyframe(map, *k, options, options.bootstrap_min_inliers, seed, *frame, &matched);
  result.matches = static_cast<int>(matched.size());
  result.inliers = pose.num_inliers;
  if (!pose.ok) return result;
  frame->cam_from_world = pose.cam_from_world;
  std::fill(frame->landmarks.begin(), frame->landmarks.end(), LandmarkId());
  for (size_t i = 0; i < matched.size(); ++i) {
    if (pose.inliers[i]) frame->landmarks[static_cast<size_t>(matched[i].first)] = matched[i].second;
  }
  result.ok = true;
  result.need_keyframe = true;
  return result;
}

}  // namespace hdpv::tracking
