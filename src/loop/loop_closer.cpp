// Loop closer: options, place recognition and geometric verification. The
// correction is in loop_closer_correct.cpp.
#include "hdpv/loop/loop_closer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <unordered_set>

#include "hdpv/core/data_dir.h"
#include "hdpv/core/error.h"
#include "hdpv/geometry/rigid3.h"
#include "hdpv/tracking/projection_matcher.h"

namespace hdpv::loop {
namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

std::filesystem::path DefaultVocabularyPath() { return core::DataDir() / "vocab" / "orb_k10_l4.voc"; }

void LoopEssentialGraphOptions::Check() const {
  core::CheckOption(covisibility_min_weight >= 1, "covisibility_min_weight", "must be >= 1");
  core::CheckOption(new_loop_weight > 0, "new_loop_weight", "must be > 0");
  core::CheckOption(keep_every >= 1, "keep_every", "must be >= 1");
  core::CheckSection("solver", solver);
}

LoopClosingOptions::LoopClosingOptions() {
  // Precision first: more inliers than the plain RANSAC default, and the
  // metric-depth scale kept close to 1.
  // The 3D-3D stage only proposes (few query features have depth); the
  // projection check over the whole panorama accepts.
  ransac.min_inliers = 10;
  ransac.min_inlier_ratio = 0.3;
  ransac.min_scale = 0.9;
  ransac.max_scale = 1.1;
  ransac.inlier_threshold = 0.15;
  ransac.relative_threshold = 0.02;
  consistency.min_consecutive = 2;
  ba.max_window_keyframes = 20;
  ba.short_window_min_ranged = 0;         // the loop's 20 keyframes whatever their ranges
  ba.solver.refine_iterations = 10;       // the loop BA as measured before local BA dropped the stage
  pose_graph.solver.max_iterations = 20;  // as ORB-SLAM; the propagated correction starts it close
  // One Ceres thread: with more, each thread sums the cost and gradient of
  // the residual blocks it happened to take, so their last bits (and, rarely,
  // a step's acceptance or the stop) depend on timing; the trajectory must
  // not (docs/architecture.md, "Threads").
  pose_graph.solver.num_threads = 1;
}

void LoopClosingOptions::Check() const {
  core::CheckOption(direct_index_levels_up >= 0, "direct_index_levels_up", "must be >= 0");
  core::CheckOption(min_score >= 0 && min_score <= 1, "min_score", "must be in [0, 1]");
  core::CheckOption(covisible_min_weight >= 1, "covisible_min_weight", "must be >= 1");
  core::CheckOption(exclude_recent_keyframes >= 0, "exclude_recent_keyframes", "must be >= 0");
  core::CheckOption(min_time_gap_s >= 0, "min_time_gap_s", "must be >= 0");
  core::CheckOption(cooldown_keyframes >= 0, "cooldown_keyframes", "must be >= 0");
  core::CheckOption(candidate_group_size >= 1, "candidate_group_size", "must be >= 1");
  core::CheckOption(max_verified >= 1, "max_verified", "must be >= 1");
  core::CheckOption(spatial_candidates >= 0, "spatial_candidates", "must be >= 0");
  core::CheckOption(spatial_radius_m >= 0, "spatial_radius_m", "must be >= 0");
  core::CheckOption(spatial_radius_fraction >= 0, "spatial_radius_fraction", "must be >= 0");
  core::CheckOption(prior_radius_scale >= 1, "prior_radius_scale", "must be >= 1");
  core::CheckSection("database", database);
  core::CheckSection("consistency", consistency);
  core::CheckOption(max_hamming > 0 && max_hamming <= 256, "max_hamming", "must be in (0, 256]");
  core::CheckOption(ratio > 0 && ratio <= 1, "ratio", "must be in (0, 1]");
  core::CheckOption(min_matches >= 3, "min_matches", "must be >= 3");
  core::CheckSection("ransac", ransac);
  core::CheckOption(max_rotation_deg >= 0 && max_rotation_deg <= 180, "max_rotation_deg",
                    "must be in [0, 180]");
  core::CheckOption(projection_radius_px > 0, "projection_radius_px", "must be > 0");
  core::CheckOption(projection_max_hamming > 0 && projection_max_hamming <= 256, "projection_max_hamming",
                    "must be in (0, 256]");
  core::CheckOption(projection_ratio > 0 && projection_ratio <= 1, "projection_ratio", "must be in (0, 1]");
  core::CheckOption(min_pose_inliers >= 6, "min_pose_inliers", "must be >= 6");
  core::CheckOption(min_structure_inliers >= 0, "min_structure_inliers", "must be >= 0");
  core::CheckOption(std::isfinite(structure_min_z_m), "structure_min_z_m", "must be finite");
  core::CheckSection("pose", pose);
  core::CheckOption(max_correction_m >= 0, "max_correction_m", "must be >= 0");
  core::CheckOption(max_correction_fraction >= 0, "max_correction_fraction", "must be >= 0");
  core::CheckOption(max_correction_deg >= 0, "max_correction_deg", "must be >= 0");
  core::CheckOption(max_correction_deg_per_km >= 0, "max_correction_deg_per_km", "must be >= 0");
  core::CheckSection("pose_graph", pose_graph);
  core::CheckSection("ba", ba);
  core::CheckOption(max_time_s >= 0, "max_time_s", "must be >= 0");
}

double LoopGateScale(const mapping::Map& map) {
  const double s = map.options().keypoint_sigma_px;
  return 1.0 / (s * s);
}

namespace {

Vocabulary LoadVocabulary(const LoopClosingOptions& options) {
  options.Check();
  if (!options.enabled) return Vocabulary();
  const std::filesystem::path path =
      options.vocabulary.empty() ? DefaultVocabularyPath() : std::filesystem::path(options.vocabulary);
  return Vocabulary::Load(path);  // InputError naming the file
}

// Keyframes up to time t, latest first, each with the path length along the
// keyframes (by time) from it to the latest.
std::vector<std::pair<KeyframeId, double>> PathsBackFrom(const mapping::Map& map, double t) {
  std::vector<std::pair<double, KeyframeId>> by_time;
  for (const auto& [id, k] : map.keyframes()) {
    if (k.timestamp_s <= t) by_time.emplace_back(k.timestamp_s, id);
  }
  std::sort(by_time.begin(), by_time.end());
  std::vector<std::pair<KeyframeId, double>> out;
  double path = 0;
  for (size_t i = by_time.size(); i-- > 0;) {
    if (i + 1 < by_time.size()) {
      path += (map.keyframe(by_time[i].second).CentreInWorld() -
               map.keyframe(by_time[i + 1].second).CentreInWorld())
                  .norm();
    }
    out.emplace_back(by_time[i].second, path);
  }
  return out;
}

// Path length along the keyframes (by time) between a and b.
double PathLength(const mapping::Map& map, KeyframeId a, KeyframeId b) {
  if (map.keyframe(a).timestamp_s > map.keyframe(b).timestamp_s) std::swap(a, b);
  for (const auto& [id, path] : PathsBackFrom(map, map.keyframe(b).timestamp_s)) {
    if (id == a) return path;
  }
  return 0;
}

// The projection check (see LoopClosingOptions): from v.candidate_from_query
// (the RANSAC hypothesis) to an accepted rigid loop with its 2D-3D inliers.
LoopVerification CheckByProjection(const mapping::Map& map, KeyframeId query, KeyframeId candidate,
                                   const std::vector<LandmarkId>& landmarks,
                                   const LoopClosingOptions& options, LoopVerification v,
                                   double radius_scale = 1.0) {
  const mapping::Keyframe& q = map.keyframe(query);
  const mapping::Keyframe& c = map.keyframe(candidate);
  const geometry::Sim3d hyp = v.candidate_from_query.Inverse() * geometry::Sim3d(c.cam_from_world);
  const geometry::Rigid3d guess(hyp.rotation.normalized(), hyp.translation / hyp.scale);

  mapping::Keyframe probe = q;  // the query with its features, matched to the loop's landmarks only
  std::fill(probe.landmarks.begin(), probe.landmarks.end(), LandmarkId());
  probe.cam_from_world = guess;
  tracking::ProjectionMatchOptions mo;
  mo.radius_px = radius_scale * options.projection_radius_px * q.camera.width() / 1024.0;
  mo.max_hamming = options.projection_max_hamming;
  mo.ratio = options.projection_ratio;
  optim::PoseOptimizer::Options pose = options.pose;
  pose.chi2_threshold *= LoopGateScale(map);
  const optim::PoseOptimizer optimizer(pose);
  int matches = 0;
  int inliers = tracking::SearchAndOptimizePose(map, landmarks, guess, mo, optimizer, &probe, &matches);
  if (inliers >= options.min_pose_inliers) {
    // Again from the optimised pose, in a tighter window: keeps the inliers
    // and adds what the hypothesis put too far off.
    mo.radius_px /= 3;
    const geometry::Rigid3d refined = probe.cam_from_world;
    inliers = tracking::SearchAndOptimizePose(map, landmarks, refined, mo, optimizer, &probe, &matches);
  }
  v.pose_inliers = inliers;
  v.pose_matches = matches;
  v.structure_inliers = 0;
  for (int f = 0; f < probe.NumFeatures(); ++f) {
    if (!probe.landmarks[f].Valid()) continue;
    const Eigen::Vector3d p_in_cam = probe.cam_from_world * map.landmark(probe.landmarks[f]).p_in_world;
    if (p_in_cam.z() > options.structure_min_z_m) ++v.structure_inliers;
  }
  if (inliers < options.min_pose_inliers) {
    v.reason = "projection check: " + std::to_string(inliers) + " pose inliers < min_pose_inliers " +
               std::to_string(options.min_pose_inliers);
    return v;
  }
  if (v.structure_inliers < options.min_structure_inliers) {
    v.reason = "projection check: " + std::to_string(v.structure_inliers) +
               " pose inliers above the road < min_structure_inliers " +
               std::to_string(options.min_structure_inliers);
    return v;
  }
  const double path_m = PathLength(map, candidate, query);
  const double moved = (probe.CentreInWorld() - q.CentreInWorld()).norm();
  const bool merge = v.merge_at.Valid();
  const double allowed = options.max_correction_m + options.max_correction_fraction * path_m +
                         (merge ? options.merge_max_correction_m : 0.0);
  if (moved > allowed) {
    v.reason = "implausible correction: " + std::to_string(moved) + " m > " + std::to_string(allowed) + " m";
    return v;
  }
  v.correction_deg = geometry::RotationDistanceDeg(q.cam_from_world, probe.cam_from_world);
  const double allowed_deg = options.max_correction_deg + options.max_correction_deg_per_km * path_m / 1000.0 +
                             (merge ? options.merge_max_correction_deg : 0.0);
  if (v.correction_deg > allowed_deg) {
    v.reason = "implausible correction: " + std::to_string(v.correction_deg) + " deg > " +
               std::to_string(allowed_deg) + " deg";
    return v;
  }
  v.candidate_from_query =
      geometry::Sim3d(c.cam_from_world) * geometry::Sim3d(probe.cam_from_world).Inverse();
  v.matches.clear();
  for (int f = 0; f < probe.NumFeatures(); ++f) {
    if (probe.landmarks[f].Valid()) v.matches.emplace_back(f, probe.landmarks[f]);
  }
  v.accepted = true;
  return v;
}

}  // namespace

LoopCloser::LoopCloser(const LoopClosingOptions& options, std::uint64_t seed)
    : LoopCloser(options, seed, LoadVocabulary(options)) {}

LoopCloser::LoopCloser(const LoopClosingOptions& options, std::uint64_t seed, Vocabulary vocabulary)
    : options_(options),
      seed_(seed),
      vocabulary_(std::move(vocabulary)),
      database_(options.database),
      consistency_(options.consistency) {
  options_.Check();
  HDPV_CHECK(!options_.enabled || !vocabulary_.Empty(), "loop closing needs a vocabulary");
}

void LoopCloser::StartSegment(KeyframeId first) {
  HDPV_CHECK(segment_starts_.empty() || segment_starts_.back().first < first,
             "segments start in keyframe order");
  segment_starts_.emplace_back(first, false);
}

void LoopCloser::MarkSegmentJoined(KeyframeId first) {
  for (auto& [start, merged] : segment_starts_) merged = merged || start == first;
}

void LoopCloser::EraseKeyframe(KeyframeId kf) {
  database_.Erase(kf);
  indexed_.erase(kf);
  recent_.erase(std::remove(recent_.begin(), recent_.end(), kf), recent_.end());
}

std::vector<KeyframeId> LoopCloser::PlaceCandidates(const cv::Mat& descriptors, int max_results) const {
  std::vector<KeyframeId> out;
  if (vocabulary_.Empty() || descriptors.empty() || max_results <= 0) return out;
  BowVector bow;
  FeatureVector unused;
  vocabulary_.Transform(DescriptorsFromMat(descriptors), &bow, &unused, options_.direct_index_levels_up);
  for (const LoopCandidate& c : database_.Query(bow, {})) {
    if (static_cast<int>(out.size()) >= max_results) break;
    out.push_back(c.keyframe);
  }
  return out;
}

const LoopCloser::Indexed& LoopCloser::Index(const mapping::Map& map, KeyframeId kf) {
  auto it = indexed_.find(kf);
  if (it != indexed_.end()) return it->second;
  Indexed ix;
  const mapping::Keyframe& k = map.keyframe(kf);
  const std::vector<Descriptor> desc =
      k.descriptors.empty() ? std::vector<Descriptor>() : DescriptorsFromMat(k.descriptors);
  vocabulary_.Transform(desc, &ix.bow, &ix.features, options_.direct_index_levels_up);
  return indexed_.emplace(kf, std::move(ix)).first->second;
}

std::vector<std::pair<KeyframeId, bool>> LoopCloser::DetectCandidates(const mapping::Map& map, KeyframeId kf,
                                                                      LoopResult* result) {
  const mapping::Keyframe& q = map.keyframe(kf);
  const BowVector& bow = Index(map, kf).bow;

  std::unordered_set<KeyframeId> exclude{kf};
  double min_score = options_.min_score;
  for (const auto& [n, w] : map.Covisible(kf, options_.covisible_min_weight)) {
    exclude.insert(n);
    if (options_.covisible_min_score && database_.Contains(n)) {
      min_score =
          std::min(min_score == options_.min_score ? 1.0 : min_score, ScoreL1(bow, Index(map, n).bow));
    }
  }
  min_score = std::max(min_score, options_.min_score);
  for (KeyframeId r : recent_) exclude.insert(r);
  if (options_.min_time_gap_s > 0) {
    for (const auto& [id, k] : map.keyframes()) {
      if (std::abs(k.timestamp_s - q.timestamp_s) < options_.min_time_gap_s) exclude.insert(id);
    }
  }

  std::vector<LoopCandidate> found = database_.Query(bow, exclude, min_score);
  found.erase(std::remove_if(found.begin(), found.end(),
                             [&](const LoopCandidate& c) { return !map.HasKeyframe(c.keyframe); }),
              found.end());
  result->candidates = static_cast<int>(found.size());

  std::vector<CandidateGroup> groups;
  for (const LoopCandidate& c : found) {
    CandidateGroup g{c.keyframe, {c.keyframe}};
    for (KeyframeId n : map.BestCovisible(c.keyframe, options_.candidate_group_size - 1))
      g.members.push_back(n);
    groups.push_back(std::move(g));
  }
  const std::vector<KeyframeId> consistent = consistency_.Update(groups);
  // Best score first (found is ordered by score).
  std::vector<std::pair<KeyframeId, bool>> out;
  for (const LoopCandidate& c : found) {
    if (std::find(consistent.begin(), consistent.end(), c.keyframe) != consistent.end()) {
      out.emplace_back(c.keyframe, false);
      if (!result->bow_score) result->bow_score = c.score;
    }
  }
  if (options_.spatial_candidates > 0) {
    std::vector<std::pair<double, KeyframeId>> near;  // (BoW score, keyframe)
    for (const auto& [id, path] : PathsBackFrom(map, q.timestamp_s)) {
      if (exclude.count(id) || !database_.Contains(id)) continue;
      const double d = (map.keyframe(id).CentreInWorld() - q.CentreInWorld()).norm();
      if (d > options_.spatial_radius_m + options_.spatial_radius_fraction * path) continue;
      near.emplace_back(ScoreL1(bow, Index(map, id).bow), id);
    }
    std::sort(near.begin(), near.end(), [](const auto& a, const auto& b) {
      return a.first > b.first || (a.first == b.first && a.second < b.second);
    });
    int added = 0;
    for (const auto& [score, near_id] : near) {
      if (added >= options_.spatial_candidates) break;
      // A copy: lambdas capture structured bindings only from C++20 (clang 14 refuses it).
      const auto id = near_id;
      if (std::any_of(out.begin(), out.end(), [&](const auto& o) { return o.first == id; })) continue;
      out.emplace_back(id, true);
      if (!result->bow_score) result->bow_score = score;
      ++added;
    }
  }
  return out;
}

LoopVerification VerifyLoopCandidate(const mapping::Map& map, const Vocabulary& vocabulary, KeyframeId query,
                                     const FeatureVector& query_features, KeyframeId candidate,
                                     const LoopClosingOptions& options, std::uint64_t seed,
                                     bool from_pose_prior, KeyframeId merge_at) {
  LoopVerification v;
  v.candidate = candidate;
  v.merge_at = merge_at;
  const mapping::Keyframe& q = map.keyframe(query);
  const mapping::Keyframe& c = map.keyframe(candidate);

  // The candidate group's landmarks, each once. Members on the query's side
  // of the loop (covisible with it, or close in time) are left out: their
  // landmarks carry the query side's drift and would pull the check towards
  // the uncorrected pose.
  std::unordered_set<KeyframeId> query_side;
  for (const auto& [n, w] : map.Covisible(query, options.covisible_min_weight)) query_side.insert(n);
  std::vector<KeyframeId> group{candidate};
  for (KeyframeId n : map.BestCovisible(candidate, options.candidate_group_size - 1)) {
    if (query_side.count(n)) continue;
    if (std::abs(map.keyframe(n).timestamp_s - q.timestamp_s) < options.min_time_gap_s) continue;
    group.push_back(n);
  }
  std::vector<LandmarkId> lms;
  std::unordered_set<LandmarkId> seen;
  for (KeyframeId g : group) {
    for (LandmarkId l : map.keyframe(g).landmarks) {
      if (!l.Valid() || !seen.insert(l).second) continue;
      const mapping::Landmark* lm = map.FindLandmark(l);
      if (lm == nullptr || lm->descriptor.empty() || lm->ObservationIn(query) != nullptr) continue;
      lms.push_back(l);
    }
  }
  // Spatial candidates without a 3D-3D hypothesis: the current estimate is one.
  auto from_estimate = [&](LoopVerification w) {
    const std::string why = w.reason;
    w.candidate_from_query = geometry::Sim3d(c.cam_from_world) * geometry::Sim3d(q.cam_from_world).Inverse();
    w.scale = 1;
    w = CheckByProjection(map, query, candidate, lms, options, std::move(w), options.prior_radius_scale);
    if (!w.accepted) w.reason = why + "; from the estimate: " + w.reason;
    return w;
  };
  if (lms.empty()) {
    v.reason = "candidate group has no landmarks";
    return v;
  }
  cv::Mat lm_desc(static_cast<int>(lms.size()), 32, CV_8U);
  for (size_t i = 0; i < lms.size(); ++i)
    std::memcpy(lm_desc.ptr(static_cast<int>(i)), map.landmark(lms[i]).descriptor.data(), 32);
  const std::vector<Descriptor> ld = DescriptorsFromMat(lm_desc);
  const std::vector<Descriptor> qd = DescriptorsFromMat(q.descriptors);
  BowVector unused;
  FeatureVector lm_features;
  vocabulary.Transform(ld, &unused, &lm_features, options.direct_index_levels_up);

  // Guided matching: only features and landmarks under the same vocabulary
  // node are compared; ratio test, then one feature per landmark.
  std::unordered_map<int, std::pair<int, int>> best_of_landmark;  // landmark index -> (feature, distance)
  auto qi = query_features.begin();
  auto li = lm_features.begin();
  while (qi != query_features.end() && li != lm_features.end()) {
    if (qi->first < li->first) {
      ++qi;
      continue;
    }
    if (li->first < qi->first) {
      ++li;
      continue;
    }
    for (int f : qi->second) {
      int best = 257, second = 257, best_l = -1;
      for (int l : li->second) {
        const int d = HammingDistance(qd[f], ld[l]);
        if (d < best) {
          second = best;
          best = d;
          best_l = l;
        } else if (d < second)
          second = d;
      }
      if (best_l < 0 || best > options.max_hamming || best >= options.ratio * second) continue;
      auto it = best_of_landmark.find(best_l);
      if (it == best_of_landmark.end() || best < it->second.second) best_of_landmark[best_l] = {f, best};
    }
    ++qi;
    ++li;
  }

  // 3D-3D: the query's side in its camera frame (its landmark, else its own
  // depth), the candidate's landmarks in the candidate's camera frame.
  std::vector<Eigen::Vector3d> pa, pb;
  std::vector<std::pair<int, int>> pairs;  // (feature, landmark index), ordered for determinism
  for (const auto& [l, fd] : best_of_landmark) pairs.emplace_back(fd.first, l);
  std::sort(pairs.begin(), pairs.end());
  for (const auto& [f, l] : pairs) {
    Eigen::Vector3d a;
    const mapping::Landmark* own = q.landmarks[f].Valid() ? map.FindLandmark(q.landmarks[f]) : nullptr;
    // The query's own depth is measured in its frame, so it carries none of
    // the drift accumulated between the keyframes that made its landmarks.
    if (options.query_depth_first && q.ranges[f] > 0)
      a = q.Bearing(f) * q.Range(f);
    else if (own != nullptr)
      a = q.cam_from_world * own->p_in_world;
    else if (q.ranges[f] > 0)
      a = q.Bearing(f) * q.Range(f);
    else
      continue;
    pa.push_back(a);
    pb.push_back(c.cam_from_world * map.landmark(lms[l]).p_in_world);
    v.matches.emplace_back(f, lms[l]);
  }
  v.num_matches = static_cast<int>(v.matches.size());
  if (v.num_matches < options.min_matches) {
    // Say how many descriptor matches had no 3D point on the query side: on
    // the sample revisit most do (features outside the tilted LiDAR's cover).
    v.reason = "too few matches (" + std::to_string(v.num_matches) + " with 3D of " +
               std::to_string(pairs.size()) + " descriptor matches)";
    return from_pose_prior ? from_estimate(std::move(v)) : v;
  }
  Sim3RansacOptions ro = options.ransac;
  ro.seed = options.ransac.seed + seed * 1000003ull + query.value;
  const Sim3RansacResult r = EstimateSim3Ransac(pa, pb, ro);
  v.num_inliers = r.num_inliers;
  v.scale = r.scale;
  v.rms_m = r.rms_error;
  v.candidate_from_query = r.b_from_a;
  if (!r.accepted) {
    v.reason = "Sim(3) rejected: " + r.reason;
    return from_pose_prior ? from_estimate(std::move(v)) : v;
  }
  if (options.max_rotation_deg > 0) {
    const double deg = Eigen::AngleAxisd(r.b_from_a.rotation).angle() * 180.0 / M_PI;
    if (deg > options.max_rotation_deg) {
      v.reason = "loop rotation " + std::to_string(deg) + " deg above max_rotation_deg";
      return v;
    }
  }
  return CheckByProjection(map, query, candidate, lms, options, std::move(v));
}

LoopResult LoopCloser::Process(mapping::Map* map, KeyframeId kf) {
  HDPV_CHECK(map != nullptr && map->HasKeyframe(kf),
             "LoopCloser::Process: keyframe " << kf << " not in the map");
  const auto t0 = std::chrono::steady_clock::now();
  LoopResult result;
  result.query = kf;
  if (!options_.enabled) {
    result.reason = "disabled";
    return result;
  }
  const Indexed& ix = Index(*map, kf);

  std::vector<std::pair<KeyframeId, bool>> candidates;
  ++since_last_loop_;
  if (since_last_loop_ <= options_.cooldown_keyframes) {
    result.reason = "cooling down after a closure";
  } else if (database_.size() == 0) {
    result.reason = "empty database";
  } else {
    candidates = DetectCandidates(*map, kf, &result);
    if (candidates.empty()) result.reason = result.candidates ? "no consistent candidate" : "no candidate";
  }
  if (!database_.Contains(kf)) database_.Add(kf, ix.bow);
  recent_.push_back(kf);
  while (static_cast<int>(recent_.size()) > options_.exclude_recent_keyframes) recent_.pop_front();

  int verified = 0;
  int verified_spatial = 0;
  for (const auto& [c, spatial] : candidates) {
    if (!spatial && verified >= options_.max_verified) continue;
    if (spatial && verified_spatial >= options_.spatial_candidates) break;
    if (options_.max_time_s > 0 && Seconds(t0) > options_.max_time_s) {
      result.reason = "max_time_s reached before verification";
      break;
    }
    ++(spatial ? verified_spatial : verified);
    result.detected = true;
    // The latest segment start between the candidate and the query that no
    // loop has joined: this loop would merge the two segments.
    KeyframeId merge_at;
    for (const auto& [first, merged] : segment_starts_) {
      if (!merged && c < first && !(kf < first)) merge_at = first;
    }
    const LoopVerification v = VerifyLoopCandidate(*map, vocabulary_, kf, indexed_.at(kf).features, c, options_,
                                                   seed_, spatial, merge_at);
    if (!v.accepted && result.candidate.Valid() &&
        std::make_pair(v.pose_inliers, v.num_inliers) < std::make_pair(result.pose_inliers, result.inliers)) {
      continue;
    }
    result.candidate = c;
    result.matches = v.num_matches;
    result.inliers = v.num_inliers;
    result.pose_inliers = v.pose_inliers;
    result.pose_matches = v.pose_matches;
    result.structure_inliers = v.structure_inliers;
    result.correction_deg = v.correction_deg;
    result.candidate_from_query = v.candidate_from_query;
    result.scale = v.scale;
    result.rms_m = v.rms_m;
    result.reason = v.reason;
    if (!v.accepted) continue;

    const LoopCorrectionStats s = CorrectLoop(map, kf, v, options_);
    result.fused = s.fused;
    result.graph_vertices = s.graph_vertices;
    result.graph_fixed = s.graph_fixed;
    result.graph_edges = s.graph_edges;
    result.graph_iterations = s.graph_iterations;
    result.graph_final_cost = s.graph_final_cost;
    result.graph_usable = s.graph_usable;
    result.correction_m = s.correction_m;
    result.pose_graph_s = s.pose_graph_s;
    result.ba_s = s.ba_s;
    result.closed = true;
    result.reason.clear();
    if (v.merge_at.Valid()) {
      MarkSegmentJoined(v.merge_at);
      ++segments_merged_;
      result.merged = true;
    }
    consistency_.Reset();
    since_last_loop_ = 0;
    break;
  }
  // Only a query's own direct index is ever read (guided matching against
  // its candidates); an older keyframe is only scored by its BoW vector. The
  // index is ~17 KB per keyframe, kept for every one until now.
  indexed_.at(kf).features = FeatureVector();
  loops_detected_ += result.detected ? 1 : 0;
  loops_closed_ += result.closed ? 1 : 0;
  result.time_s = Seconds(t0);
  total_time_s_ += result.time_s;
  return result;
}

}  // namespace hdpv::loop
