#pragma once
// Loop closing on the map (ORB-SLAM's LoopClosing, single-threaded): BoW
// place recognition with consistency over consecutive keyframes, Sim(3)
// verification on 3D-3D correspondences (depth is metric, so the scale is
// reported and bounded near 1), then correction: the correction propagated to
// the query's covisible keyframes and their landmarks, duplicate landmarks
// fused, loop edges added, a Sim(3) pose graph over the essential graph
// (spanning tree + strong covisibility + loop edges, gauge fixed at the loop
// candidate), landmarks moved with their reference keyframe, and optionally a
// bundle adjustment over the loop's keyframes and landmarks.
//
// Call Process() once per new keyframe, after local mapping has finished with
// it. Expected failures (no candidate, rejected geometry, unusable graph) are
// return values.
#include <deque>
#include <filesystem>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "hdpv/core/config.h"
#include "hdpv/core/ids.h"
#include "hdpv/loop/keyframe_database.h"
#include "hdpv/loop/sim3_ransac.h"
#include "hdpv/loop/vocabulary.h"
#include "hdpv/mapping/local_ba.h"
#include "hdpv/mapping/map.h"
#include "hdpv/optim/pose_optimizer.h"
#include "hdpv/optim/sim3_pose_graph.h"

namespace hdpv::loop {

// The committed vocabulary (data/vocab/), found with core::DataDir().
std::filesystem::path DefaultVocabularyPath();

struct LoopEssentialGraphOptions {
  int covisibility_min_weight = 100;  // shared landmarks for a covisibility edge (ORB-SLAM: 100)
  bool use_covisibility = true;       // strong covisibility edges besides the spanning tree
  bool use_loop_edges = true;         // previous loops' edges (the new loop's always join)
  double new_loop_weight =
      10;  // information of the new loop connections (others: identity); verified by RANSAC
  // Start the solve with the loop's correction spread over the keyframes made
  // since the candidate, in proportion to the path travelled (screw
  // interpolation: Exp(a Log V), the same in any frame), instead of only on
  // the query's covisible keyframes. On a 5000-keyframe ring the plain start
  // left LM far from the minimum after 20 iterations (docs/loop_closing.md).
  bool distribute_correction = true;
  // Optimise only the keyframes made since the candidate (and the query's
  // covisible ones); keyframes they share an edge with are fixed vertices and
  // everything older is left out: the drift being corrected accumulated on
  // that path, and the cost follows the loop, not the map (0.43 s for a
  // 1000-keyframe loop in a 5000-keyframe map). Off by default: on yuto21 it
  // cost accuracy (ATE 1.016 -> 1.149 m, RTE 0.419 -> 0.480 %,
  // docs/loop_closing.md "Cost"); ORB-SLAM solves over every keyframe.
  bool bound_to_loop = false;
  // A coarser graph: of the free keyframes (in id order) only every
  // keep_every-th is a vertex, besides the query's connected ones, those with
  // loop edges and the last; each dropped keyframe's edges go to the kept one
  // before it, and after the solve it takes the correction interpolated
  // between the kept ones around it. 1: every keyframe (ORB-SLAM's graph).
  // 4: a 5000-keyframe loop in 0.43 s instead of 2.9 s, with the same
  // accuracy on the sample, yuto21 (six start frames) and seqB 7 km; on a
  // synthetic ring it ends further from the truth (docs/loop_closing.md "Cost").
  int keep_every = 4;
  optim::Sim3PoseGraphOptions solver;

  template <class V>
  void VisitFields(V& v) {
    v.Field("covisibility_min_weight", covisibility_min_weight, "shared landmarks for a covisibility edge");
    v.Field("use_covisibility", use_covisibility, "add strong covisibility edges to the spanning tree");
    v.Field("use_loop_edges", use_loop_edges, "add edges of earlier loop closures");
    v.Field("new_loop_weight", new_loop_weight, "information weight of the new loop's connections");
    v.Field("distribute_correction", distribute_correction,
            "start from the correction spread along the path since the candidate");
    v.Field("bound_to_loop", bound_to_loop,
            "optimise only keyframes made since the candidate (neighbours fixed)");
    v.Field("keep_every", keep_every,
            "every n-th free keyframe is a vertex, the others follow by interpolation (1: all)");
    v.Section("solver", solver);
  }
  void Check() const;
};

struct LoopClosingOptions {
  bool enabled = true;
  std::string vocabulary;          // empty: DefaultVocabularyPath()
  int direct_index_levels_up = 2;  // guided matching under vocabulary nodes this far above the words

  // Place recognition.
  double min_score = 0.01;  // BoW L1 score floor for a candidate
  bool covisible_min_score =
      true;  // also require >= the lowest score of the query's covisible keyframes (ORB-SLAM)
  // "Covisible" for the exclusion and the score floor: sharing at least this
  // many landmarks (ORB-SLAM's connection threshold). A single shared landmark
  // is too weak: in a town of repeated facades stray matches link the query
  // to most of the map and would exclude the true place.
  int covisible_min_weight = 15;
  int exclude_recent_keyframes = 30;  // the last N keyframes are never candidates
  double min_time_gap_s = 10.0;       // nor keyframes closer in time than this
  int cooldown_keyframes = 10;        // keyframes after a closure before the next detection
  int candidate_group_size = 5;       // a candidate's group: itself + its best covisible keyframes
  int max_verified = 3;               // consistent candidates verified per keyframe, best score first
  // Candidates from the metric pose estimate besides BoW: keyframes (outside
  // the exclusions) whose estimated centre lies within spatial_radius_m +
  // spatial_radius_fraction * (path since them) of the query, best BoW score
  // first, verified without the consistency check (the projection check
  // decides). BoW alone ranks repeated facades and parked cars about as high
  // as the true place; drift on these sequences is ~1 %, so the estimate
  // points at it. When the 3D-3D stage finds no hypothesis for such a
  // candidate, the projection check starts from the current estimate with its
  // window widened by prior_radius_scale.
  int spatial_candidates = 2;  // 0: BoW only
  double spatial_radius_m = 5.0;
  double spatial_radius_fraction = 0.05;
  double prior_radius_scale = 2.0;
  KeyframeDatabaseOptions database;
  LoopConsistencyOptions consistency;

  // Geometric verification.
  int max_hamming = 50;           // descriptor match threshold (bits of 256)
  double ratio = 0.8;             // best / second-best distance
  int min_matches = 12;           // 3D-3D matches needed before RANSAC (the projection check decides)
  bool query_depth_first = true;  // query side from its own depth where it has one (else its landmark)
  Sim3RansacOptions ransac;       // defaults tightened in the constructor below
  double max_rotation_deg =
      0;  // > 0: reject larger loop rotations (0: any; opposite-direction revisits turn ~180)
  // Projection check of the 3D-3D hypothesis (ORB-SLAM's SearchBySim3 +
  // OptimizeSim3 + SearchByProjection; rigid, since depth is metric): the
  // candidate group's landmarks are projected into the query with it, matched
  // in a window, the query pose is optimised against them, searched again from
  // the optimised pose and re-optimised. Only this many bearing inliers, spread
  // over the whole panorama, accept the loop.
  double projection_radius_px = 15;  // first window (px at 1024 width, octave 0); the second is a third
  int projection_max_hamming = 50;
  double projection_ratio = 0.8;
  // 70: over the 9 runs of docs/results.md every place > 50 m away reached at
  // most 42 (1.7x margin), while true revisits stopped at 78 twice (a seqD
  // opposite-lane and a seqC crossing revisit, both missed at 80).
  int min_pose_inliers = 70;
  // Of those, at least min_structure_inliers must lie above structure_min_z_m
  // in the query camera (z up: the panorama is upright): road markings repeat
  // at every intersection. Over seqB 2 km and 7 km, seqC 8.8 km, seqD and
  // seqC22, 334 wrong places reached 30-106 pose inliers, 24 of them >= 70,
  // with 0-3 above -1 m (crosswalks); the 22 true closures had 18-78
  // (measured at commit 8f112cb). 10 sits between the two.
  double structure_min_z_m = -1.0;
  int min_structure_inliers = 10;
  // The chi2 thresholds of `pose` and of `ba.solver` are stated at a 1 px
  // keypoint sigma: min_pose_inliers and the loop BA were calibrated with that
  // 2.45 px gate. They are scaled by LoopGateScale at use, so the gate stays
  // 2.45 px whatever features.keypoint_sigma_px is.
  optim::PoseOptimizer::Options pose;
  // Plausibility: the query may move by at most max_correction_m +
  // max_correction_fraction * (path length from the candidate to the query);
  // a larger jump is more likely a wrong place than drift (RTE is ~1-2 %).
  // 0.05: ten times the RTE of our runs. A wrong place 100 m away after
  // 1.2 km of path passed the earlier 0.1 (seqC22, commit ce8b94f).
  double max_correction_m = 2.0;
  double max_correction_fraction = 0.05;
  // The same for the query's rotation: at most max_correction_deg +
  // max_correction_deg_per_km * (path length in km). Yaw drifts by about
  // 1 deg per km here (docs/results.md); that wrong place, seen from the
  // opposite direction, asked for 180 deg with 76 pose inliers.
  double max_correction_deg = 10.0;
  double max_correction_deg_per_km = 5.0;
  // A loop whose candidate lies before the start of a map segment that no
  // loop has joined yet (tracking was lost and a new segment started at the
  // motion model's guess, StartSegment) merges the two: the break's own error
  // is that guess's, unbounded by the drift, so these are added to the
  // bounds above. The geometric checks are the same as for any loop.
  double merge_max_correction_m = 100.0;
  double merge_max_correction_deg = 180.0;

  // Correction.
  LoopEssentialGraphOptions pose_graph;
  bool loop_ba = true;         // bundle adjustment over the loop's keyframes and landmarks afterwards
  mapping::LocalBAOptions ba;  // its window (the query, now covisible with the candidate side)
  double max_time_s = 0;       // > 0: stop verifying further candidates past this time

  LoopClosingOptions();

  template <class V>
  void VisitFields(V& v) {
    v.Field("enabled", enabled, "detect and close loops");
    v.Field("vocabulary", vocabulary, "vocabulary file (empty: the committed data/vocab one)");
    v.Field("direct_index_levels_up", direct_index_levels_up,
            "guided matching under nodes this far above the words");
    v.Field("min_score", min_score, "BoW score floor for a candidate");
    v.Field("covisible_min_score", covisible_min_score, "require >= lowest score of the covisible keyframes");
    v.Field("covisible_min_weight", covisible_min_weight, "shared landmarks that make a keyframe covisible");
    v.Field("exclude_recent_keyframes", exclude_recent_keyframes,
            "the last N keyframes are never candidates");
    v.Field("min_time_gap_s", min_time_gap_s, "s, candidates must be at least this far in time");
    v.Field("cooldown_keyframes", cooldown_keyframes, "keyframes after a closure before detecting again");
    v.Field("candidate_group_size", candidate_group_size,
            "candidate + best covisible keyframes matched against");
    v.Field("max_verified", max_verified, "consistent candidates verified per keyframe");
    v.Field("spatial_candidates", spatial_candidates,
            "candidates near the estimated pose verified per keyframe (0: off)");
    v.Field("spatial_radius_m", spatial_radius_m, "m, search radius of spatial candidates (constant part)");
    v.Field("spatial_radius_fraction", spatial_radius_fraction,
            "search radius growth per metre of path since them");
    v.Field("prior_radius_scale", prior_radius_scale,
            "projection window scale when starting from the estimate");
    v.Section("database", database);
    v.Section("consistency", consistency);
    v.Field("max_hamming", max_hamming, "descriptor match threshold (bits)");
    v.Field("ratio", ratio, "best / second-best match distance");
    v.Field("min_matches", min_matches, "descriptor matches needed before RANSAC");
    v.Field("query_depth_first", query_depth_first,
            "query points from its own depth where known (else from its landmarks)");
    v.Section("ransac", ransac);
    v.Field("max_rotation_deg", max_rotation_deg, "reject larger loop rotations (0: any)");
    v.Field("projection_radius_px", projection_radius_px, "projection check window (px at 1024 width)");
    v.Field("projection_max_hamming", projection_max_hamming, "projection check descriptor threshold (bits)");
    v.Field("projection_ratio", projection_ratio, "projection check best/second-best ratio");
    v.Field("min_pose_inliers", min_pose_inliers, "bearing inliers of the optimised query pose to accept");
    v.Field("structure_min_z_m", structure_min_z_m,
            "m, query camera frame (z up): pose inliers above this are on structure, not the road");
    v.Field("min_structure_inliers", min_structure_inliers,
            "pose inliers on structure to accept (0: no check)");
    v.Section("pose", pose);
    v.Field("max_correction_m", max_correction_m, "m, largest plausible query correction (constant part)");
    v.Field("max_correction_fraction", max_correction_fraction,
            "largest plausible correction per metre of path since the candidate");
    v.Field("max_correction_deg", max_correction_deg,
            "deg, largest plausible query rotation correction (constant part)");
    v.Field("merge_max_correction_m", merge_max_correction_m,
            "m added to the plausible correction when a loop merges an unjoined map segment");
    v.Field("merge_max_correction_deg", merge_max_correction_deg,
            "deg added to the plausible rotation correction when a loop merges an unjoined map segment");
    v.Field("max_correction_deg_per_km", max_correction_deg_per_km,
            "largest plausible rotation correction per km of path since the candidate (deg)");
    v.Section("pose_graph", pose_graph);
    v.Field("loop_ba", loop_ba, "bundle adjustment over the loop's keyframes and landmarks");
    v.Section("ba", ba);
    v.Field("max_time_s", max_time_s, "s, stop verifying candidates past this (0: no limit)");
  }
  void Check() const;
};

struct LoopResult {
  bool detected = false;  // a consistent candidate reached geometric verification
  bool closed = false;    // verified and the correction applied
  KeyframeId query;
  KeyframeId candidate;  // the verified (or best rejected) candidate
  double bow_score = 0;
  int candidates = 0;                    // database candidates after exclusion
  int matches = 0;                       // descriptor matches of the candidate
  int inliers = 0;                       // Sim(3) RANSAC inliers
  int pose_inliers = 0;                  // projection check inliers
  int pose_matches = 0;                  // projection check matches the pose was optimised on
  int structure_inliers = 0;             // pose inliers above the road (see min_structure_inliers)
  geometry::Sim3d candidate_from_query;  // of the verified (or best rejected) candidate
  double scale = 1;                      // estimated Sim(3) scale (metric depth: ~1)
  double rms_m = 0;                      // RANSAC inlier rms
  int fused = 0;                         // landmarks fused or linked
  int graph_vertices = 0;  // see LoopCorrectionStats
  int graph_fixed = 0;
  int graph_edges = 0;
  int graph_iterations = 0;
  double graph_final_cost = 0;
  bool graph_usable = false;
  double correction_m = 0;    // how far the query keyframe moved
  double correction_deg = 0;  // how far the projection check turned the query (deg)
  double time_s = 0;          // whole Process()
  double pose_graph_s = 0;
  double ba_s = 0;
  bool merged = false;  // the loop joined the query's map segment to the candidate's
  std::string reason;  // why not closed (empty when closed)
};

// (1 px / map's keypoint sigma)^2: turns a chi2 threshold stated at a 1 px
// keypoint sigma into one for the map's bearing sigmas (see `pose` above).
double LoopGateScale(const mapping::Map& map);

// Geometric verification of one candidate (exposed for tests and tools).
struct LoopVerification {
  bool accepted = false;
  KeyframeId candidate;
  // Valid: the first keyframe of the query's map segment, which starts after
  // the candidate and no loop has joined yet: the loop merges the segments
  // (wider plausibility bounds; the correction moves that segment whole).
  KeyframeId merge_at;
  geometry::Sim3d candidate_from_query;  // p_in_candidate = S * p_in_query (rigid once accepted)
  int pose_inliers = 0;                  // projection check
  int pose_matches = 0;                  // its matches (before the inlier test)
  int structure_inliers = 0;             // see LoopResult
  double correction_deg = 0;             // rotation of the query's pose by the projection check
  int num_matches = 0;
  int num_inliers = 0;
  double scale = 1;
  double rms_m = 0;
  // Query feature -> candidate-group landmark: all matches, or only the
  // inliers once accepted.
  std::vector<std::pair<int, LandmarkId>> matches;
  std::string reason;
};
// from_pose_prior: when the 3D-3D stage fails, run the projection check from
// the current pose estimate (spatial candidates).
LoopVerification VerifyLoopCandidate(const mapping::Map& map, const Vocabulary& vocabulary, KeyframeId query,
                                     const FeatureVector& query_features, KeyframeId candidate,
                                     const LoopClosingOptions& options, std::uint64_t seed,
                                     bool from_pose_prior = false, KeyframeId merge_at = KeyframeId());

struct LoopCorrectionStats {
  int connected = 0;  // query + covisible keyframes moved by the propagated correction
  int fused = 0;      // landmarks fused or linked to the query
  int graph_vertices = 0;  // free and fixed
  int graph_fixed = 0;     // the candidate and, when bounded, the boundary
  int graph_edges = 0;
  int graph_iterations = 0;
  double graph_initial_cost = 0;
  double graph_final_cost = 0;
  bool graph_usable = false;
  double correction_m = 0;
  double pose_graph_s = 0;
  double ba_s = 0;
};
// Applies an accepted verification to the map (see the file comment).
LoopCorrectionStats CorrectLoop(mapping::Map* map, KeyframeId query, const LoopVerification& loop,
                                const LoopClosingOptions& options);

class LoopCloser {
 public:
  // Loads the vocabulary: InputError naming the file when missing or corrupt.
  LoopCloser(const LoopClosingOptions& options, std::uint64_t seed);
  // With a vocabulary at hand (tests).
  LoopCloser(const LoopClosingOptions& options, std::uint64_t seed, Vocabulary vocabulary);

  // See the file comment. kf must be in the map (ContractError otherwise).
  LoopResult Process(mapping::Map* map, KeyframeId kf);

  // Keyframes whose BoW vectors score best against these descriptors (a
  // frame's, N x 32 CV_8U), best first, at most max_results and at most the
  // database's max_results: relocalisation's place recognition. Keyframes
  // are in the database once Process has seen them.
  std::vector<KeyframeId> PlaceCandidates(const cv::Mat& descriptors, int max_results) const;

  // A new map segment starts at this keyframe (tracking was lost; the first
  // segment needs no call). A later loop from it to a keyframe before it
  // merges the segments (LoopClosingOptions::merge_max_correction_m).
  void StartSegment(KeyframeId first);
  // The segment starting at `first` was joined to the map before it by other
  // means (tracking rejoined it): a later loop across it is an ordinary one.
  void MarkSegmentJoined(KeyframeId first);
  int segments_merged() const { return segments_merged_; }

  // Drops a culled keyframe from the database (no-op when absent).
  void EraseKeyframe(KeyframeId kf);

  // Everything Process() carries from one keyframe to the next, bit for bit
  // (checkpoints; src/loop/loop_state.cpp). The vocabulary and options are
  // not stored: the resumed run loads them from its configuration.
  void SaveState(core::BinaryWriter* w) const;
  void LoadState(core::BinaryReader* r);

  const Vocabulary& vocabulary() const { return vocabulary_; }
  // The keyframe's BoW vector once Process has seen it (nullptr before).
  const BowVector* Bow(KeyframeId kf) const {
    const auto it = indexed_.find(kf);
    return it == indexed_.end() ? nullptr : &it->second.bow;
  }
  const LoopClosingOptions& options() const { return options_; }
  int loops_detected() const { return loops_detected_; }
  int loops_closed() const { return loops_closed_; }
  double total_time_s() const { return total_time_s_; }

 private:
  struct Indexed {
    BowVector bow;
    FeatureVector features;  // emptied once the keyframe was processed as a query
  };
  const Indexed& Index(const mapping::Map& map, KeyframeId kf);
  // BoW candidates (consistent, best first; .second false), then spatial ones (.second true).
  std::vector<std::pair<KeyframeId, bool>> DetectCandidates(const mapping::Map& map, KeyframeId kf,
                                                            LoopResult* result);

  LoopClosingOptions options_;
  std::uint64_t seed_;
  Vocabulary vocabulary_;
  KeyframeDatabase database_;
  LoopConsistencyChecker consistency_;
  std::unordered_map<KeyframeId, Indexed> indexed_;
  std::deque<KeyframeId> recent_;
  int since_last_loop_ = 1 << 30;
  int loops_detected_ = 0;
  int loops_closed_ = 0;
  double total_time_s_ = 0;
  // First keyframe of each map segment after the first, and whether a loop
  // has joined it to the keyframes before it.
  std::vector<std::pair<KeyframeId, bool>> segment_starts_;
  int segments_merged_ = 0;
};

}  // namespace hdpv::loop
