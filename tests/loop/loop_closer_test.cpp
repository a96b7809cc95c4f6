// LoopCloser on hand-built maps: a ring of keyframes driven with injected
// drift whose end re-observes the start through duplicate landmarks (as
// tracking does once the old points left the local map).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <random>
#include <unordered_set>

#include "hdpv/core/error.h"
#include "hdpv/loop/loop_closer.h"

namespace hdpv::loop {
namespace {

using geometry::Rigid3d;

struct Ring {
  int num_keyframes = 60;
  double radius = 25;
  std::vector<Rigid3d> truth;  // cam_from_world
  std::vector<Rigid3d> drift;  // est_world_from_true_world at keyframe k
  std::vector<Eigen::Vector3d> points;
  std::vector<cv::Mat> descriptors;
};

// Points at heights in [z_min, z_max] (m, world z up; the cameras sit at 0).
Ring MakeRing(int n, std::mt19937& rng, double drift_scale = 1.0, double z_min = -2, double z_max = 8) {
  Ring r;
  r.num_keyframes = n;
  r.radius = std::max(25.0, 2.6 * n / (2 * M_PI));  // ~2.6 m between keyframes
  for (int k = 0; k < n; ++k) {
    const double a = 2 * M_PI * k / n;
    const Eigen::Vector3d c(r.radius * std::cos(a), r.radius * std::sin(a), 0);
    // x forward along the ring, z up.
    const Eigen::Quaterniond q(Eigen::AngleAxisd(a + M_PI / 2, Eigen::Vector3d::UnitZ()));
    r.truth.push_back(Rigid3d(q, c).Inverse());
    const double t = drift_scale * static_cast<double>(k) / n;
    Eigen::Matrix<double, 6, 1> xi;
    xi << 0.002 * t, -0.003 * t, 0.08 * t, 1.5 * t, -1.0 * t, 0.3 * t;  // ~4.6 deg, ~1.8 m at the end
    r.drift.push_back(Rigid3d::Exp(xi));
  }
  std::uniform_real_distribution<double> ua(0, 2 * M_PI), uz(z_min, z_max), u(0, 1);
  for (int j = 0; j < 40 * n; ++j) {
    const double a = ua(rng), rad = u(rng) < 0.5 ? r.radius - 7 - 3 * u(rng) : r.radius + 7 + 3 * u(rng);
    r.points.emplace_back(rad * std::cos(a), rad * std::sin(a), uz(rng));
    cv::Mat d(1, 32, CV_8U);
    for (int b = 0; b < 32; ++b) d.at<uint8_t>(0, b) = static_cast<uint8_t>(rng() & 0xff);
    r.descriptors.push_back(d);
  }
  return r;
}

// Builds keyframe k (est pose = truth with drift), linking each visible point
// to its current landmark, or to a new one when it has not been seen for
// more than `forget` keyframes. descriptor_of[j] swaps appearances (the wrong-place case).
class RingMapper {
 public:
  RingMapper(const Ring& ring, std::vector<int> descriptor_of, std::mt19937* rng)
      : ring_(ring), descriptor_of_(std::move(descriptor_of)), rng_(rng),
        current_(ring.points.size()), last_seen_(ring.points.size(), -1000) {}

  KeyframeId Add(mapping::Map* map, int k, int forget = 5, double view_m = 15) {
    const Rigid3d& cw = ring_.truth[k];
    mapping::Keyframe kf;
    kf.frame = FrameId(static_cast<uint32_t>(k));
    kf.timestamp_s = k;
    kf.cam_from_world = cw * ring_.drift[k].Inverse();
    kf.camera = geometry::EquirectCamera(1024, 512);
    std::vector<int> visible;
    for (size_t j = 0; j < ring_.points.size(); ++j) {
      if ((cw * ring_.points[j]).norm() < view_m) visible.push_back(static_cast<int>(j));
    }
    kf.descriptors = cv::Mat(static_cast<int>(visible.size()), 32, CV_8U);
    for (size_t f = 0; f < visible.size(); ++f) {
      const int j = visible[f];
      const Eigen::Vector3d p = cw * ring_.points[j];
      kf.octaves.push_back(0);
      kf.bearings.push_back(p.normalized().cast<float>());
      kf.ranges.push_back(static_cast<float>(p.norm()));
      cv::Mat row = kf.descriptors.row(static_cast<int>(f));
      ring_.descriptors[descriptor_of_[j]].copyTo(row);
      row.at<uint8_t>(0, (*rng_)() % 32) ^= static_cast<uint8_t>(1u << ((*rng_)() % 8));
      if (!current_[j].Valid() || k - last_seen_[j] > forget) {
        mapping::Landmark lm;
        lm.p_in_world = ring_.drift[k] * ring_.points[j];
        lm.descriptor = ring_.descriptors[descriptor_of_[j]].clone();
        current_[j] = map->AddLandmark(lm);
        ++created_;
      }
      last_seen_[j] = k;
      kf.landmarks.push_back(current_[j]);
    }
    const KeyframeId id = map->AddKeyframe(std::move(kf));
    for (size_t f = 0; f < visible.size(); ++f) {
      map->MutableLandmark(current_[visible[f]]).created_by = map->landmark(current_[visible[f]]).created_by.Valid()
                                                               ? map->landmark(current_[visible[f]]).created_by
                                                               : id;
    }
    return id;
  }
  int created() const { return created_; }
  void set_descriptor_of(std::vector<int> d) { descriptor_of_ = std::move(d); }

 private:
  const Ring& ring_;
  std::vector<int> descriptor_of_;
  std::mt19937* rng_;
  std::vector<LandmarkId> current_;
  std::vector<int> last_seen_;
  int created_ = 0;
};

unsigned closed_candidate(const LoopResult& r) { return r.candidate.value; }

// Every point keeps its own appearance (RingMapper's descriptor_of).
std::vector<int> Identity(const Ring& ring) {
  std::vector<int> v(ring.points.size());
  std::iota(v.begin(), v.end(), 0);
  return v;
}

Vocabulary TrainOn(const Ring& ring) {
  std::vector<std::vector<Descriptor>> images(20);
  for (size_t j = 0; j < ring.descriptors.size(); ++j) {
    images[j % images.size()].push_back(DescriptorsFromMat(ring.descriptors[j])[0]);
  }
  VocabularyOptions vo;
  vo.branching = 8;
  vo.levels = 3;
  vo.seed = 3;
  return Vocabulary::Train(images, vo);
}

LoopClosingOptions TestOptions() {
  LoopClosingOptions o;
  o.exclude_recent_keyframes = 10;
  o.min_time_gap_s = 10;
  o.ba.solver.max_time_s = 2.0;
  return o;
}

// Against the truth seen through gauge (est_world_from_true_world), e.g. the
// fixed candidate's drift.
double MaxCentreError(const mapping::Map& map, const Ring& ring, const std::vector<KeyframeId>& ids,
                      const Rigid3d& gauge = Rigid3d::Identity()) {
  double e = 0;
  for (size_t k = 0; k < ids.size(); ++k) {
    const Eigen::Vector3d est = map.keyframe(ids[k]).CentreInWorld();
    e = std::max(e, (est - gauge * ring.truth[k].Inverse().translation).norm());
  }
  return e;
}

TEST(LoopCloser, ClosesDriftedRingAndFusesLandmarks) {
  std::mt19937 rng(5);
  const Ring ring = MakeRing(60, rng);
  const std::vector<int> identity = Identity(ring);
  RingMapper mapper(ring, identity, &rng);
  LoopCloser closer(TestOptions(), 7, TrainOn(ring));
  mapping::Map map;
  std::vector<KeyframeId> ids;
  LoopResult closed;
  double error_before = 0;
  for (int k = 0; k < ring.num_keyframes; ++k) {
    ids.push_back(mapper.Add(&map, k));
    error_before = MaxCentreError(map, ring, ids);
    const size_t landmarks_before = map.NumLandmarks();
    const LoopResult r = closer.Process(&map, ids.back());
    ASSERT_NE(closer.Bow(ids.back()), nullptr);
    EXPECT_FALSE(closer.Bow(ids.back())->empty());
    if (r.closed) {
      closed = r;
      EXPECT_LT(map.NumLandmarks(), landmarks_before);
      break;
    }
  }
  ASSERT_TRUE(closed.closed) << closed.reason;
  map.CheckConsistency();
  // The candidate lies at the start of the ring, the query near its end.
  const int query_index = static_cast<int>(ids.size()) - 1;
  const int cand_index = static_cast<int>(closed.candidate.value);
  EXPECT_GT(query_index, 45);
  EXPECT_LT(std::min(cand_index, ring.num_keyframes - cand_index), 12);
  EXPECT_NEAR(closed.scale, 1.0, 0.02);
  EXPECT_GE(closed.inliers, 30);
  EXPECT_GT(closed.fused, 30);
  EXPECT_TRUE(closed.graph_usable);
  EXPECT_EQ(closer.loops_closed(), 1);
  // Loop edges on both sides.
  EXPECT_EQ(map.keyframe(ids.back()).loop_edges.size(), 1u);
  EXPECT_EQ(map.keyframe(closed.candidate).loop_edges.size(), 1u);
  // Drift removed: the candidate side barely drifted, and the whole ring now
  // agrees with it.
  const Rigid3d& gauge = ring.drift[cand_index];
  const double error_after = MaxCentreError(map, ring, ids, gauge);
  std::printf("ring: closed %d -> %d, %d inliers, scale %.4f, fused %d, max error %.3f -> %.3f m, %.3f s\n", query_index, cand_index, closed.inliers, closed.scale, closed.fused, error_before, error_after, closed.time_s);
  EXPECT_GT(error_before, 1.0);
  EXPECT_LT(error_after, 0.25 * error_before) << error_before << " -> " << error_after;
  // The two sides of the loop agree: the query sits where the candidate's
  // final pose says (the loop BA may move the candidate side too, so its
  // final pose is the reference, not its pre-loop one).
  const Rigid3d final_gauge =
      map.keyframe(closed.candidate).cam_from_world.Inverse() * ring.truth[cand_index];
  // 15 cm: at min_pose_inliers 70 the ring closes at the first keyframe that
  // passes, with 78 pose inliers: 10.4 cm with a 1 px keypoint sigma, 13.3 cm
  // with the 0.5 px default (bearings weigh 4x more against the ranges, and
  // the drifted landmarks make the two disagree); at 80 it closed one
  // keyframe later with 121 (< 10 cm).
  EXPECT_LT((map.keyframe(ids.back()).CentreInWorld() - final_gauge * ring.truth[query_index].Inverse().translation)
                .norm(),
            0.15);
  // Landmarks moved with their keyframes: those seen by the query lie near the truth.
  double lm_err = 0;
  int n = 0;
  const mapping::Keyframe& q = map.keyframe(ids.back());
  for (int f = 0; f < q.NumFeatures(); ++f) {
    if (!q.landmarks[f].Valid()) continue;
    const Eigen::Vector3d truth_in_cam = q.Bearing(f) * q.Range(f);  // exact: ranges are noise-free
    lm_err += (q.cam_from_world * map.landmark(q.landmarks[f]).p_in_world - truth_in_cam).norm();
    ++n;
  }
  ASSERT_GT(n, 0);
  EXPECT_LT(lm_err / n, 0.3);
}

// Tracking was lost at keyframe 30 of the ring and a new map segment started
// at a guess 15 m and 30 deg off, with landmarks of its own (the pipeline's
// SlamSystem after a loss; Map::AddKeyframe hangs its first keyframe from the
// one before the break). The loop back to the start is refused as an
// implausible correction while the closer does not know of the break; told
// of it (StartSegment), it merges the segments: the second moves whole onto
// the first, without the edge across the break bending it.
TEST(LoopCloser, LoopAcrossASegmentBreakMergesTheSegments) {
  for (const bool announced : {false, true}) {
    SCOPED_TRACE(announced ? "break announced" : "break not announced");
    std::mt19937 rng(5);
    Ring ring = MakeRing(60, rng);
    const int brk = 30;
    const Rigid3d guess_error(Eigen::Quaterniond(Eigen::AngleAxisd(30 * M_PI / 180, Eigen::Vector3d::UnitZ())),
                              Eigen::Vector3d(10, -11, 0));
    for (int k = brk; k < ring.num_keyframes; ++k) ring.drift[k] = guess_error * ring.drift[k];
    RingMapper first(ring, Identity(ring), &rng), second(ring, Identity(ring), &rng);
    LoopCloser closer(TestOptions(), 7, TrainOn(ring));
    mapping::Map map;
    std::vector<KeyframeId> ids;
    LoopResult closed;
    int implausible = 0;
    double error_before = 0;
    for (int k = 0; k < ring.num_keyframes; ++k) {
      ids.push_back((k < brk ? first : second).Add(&map, k));
      if (k == brk) {
        EXPECT_EQ(map.keyframe(ids.back()).parent, ids[brk - 1]);
        if (announced) closer.StartSegment(ids.back());
      }
      error_before = MaxCentreError(map, ring, ids);
      const LoopResult r = closer.Process(&map, ids.back());
      implausible += r.reason.find("implausible correction") != std::string::npos;
      if (r.closed) {
        closed = r;
        break;
      }
    }
    if (!announced) {
      EXPECT_EQ(closer.loops_closed(), 0);
      EXPECT_GT(implausible, 0);
      continue;
    }
    ASSERT_TRUE(closed.closed) << closed.reason;
    EXPECT_TRUE(closed.merged);
    EXPECT_EQ(closer.segments_merged(), 1);
    map.CheckConsistency();
    const int cand_index = static_cast<int>(closed.candidate.value);
    const double error_after = MaxCentreError(map, ring, ids, ring.drift[cand_index]);
    std::printf("merge: closed %zu -> %d, moved %.2f m, turned %.1f deg, max error %.3f -> %.3f m\n", ids.size() - 1,
                cand_index, closed.correction_m, closed.correction_deg, error_before, error_after);
    EXPECT_GT(error_before, 10.0);
    // What is left is the second segment's own drift (~1.8 deg over its
    // 60 m): with nothing across the break it hangs whole from the loop at
    // its end (1.58 m). Bent by the break's edge it would be far worse.
    EXPECT_LT(error_after, 2.0);
  }
}

// The ring's drift turns the query by ~4 deg: a rotation bound below that
// refuses the loop, naming the bound; the default bound accepts it (above).
TEST(LoopCloser, RefusesAnImplausibleRotationCorrection) {
  std::mt19937 rng(5);
  const Ring ring = MakeRing(60, rng);
  const std::vector<int> identity = Identity(ring);
  RingMapper mapper(ring, identity, &rng);
  LoopClosingOptions o = TestOptions();
  o.max_correction_deg = 2.0;
  o.max_correction_deg_per_km = 0.0;
  LoopCloser closer(o, 7, TrainOn(ring));
  mapping::Map map;
  int refused = 0;
  for (int k = 0; k < ring.num_keyframes; ++k) {
    const LoopResult r = closer.Process(&map, mapper.Add(&map, k));
    EXPECT_FALSE(r.closed) << "keyframe " << k << " turned " << r.correction_deg << " deg";
    if (r.reason.find(" deg > 2.0") != std::string::npos) {
      ++refused;
      EXPECT_GT(r.correction_deg, 2.0);
    }
  }
  EXPECT_GT(refused, 0);
  EXPECT_EQ(closer.loops_closed(), 0);
}

// The same drifted ring with every point on the road, 2.6 m below the
// cameras (road markings: they repeat at every intersection). Bearings alone
// would accept it (the same ring with the check off closes); the structure
// check refuses it, naming the option.
TEST(LoopCloser, RefusesALoopSeenOnlyOnTheRoad) {
  for (const int min_structure : {10, 0}) {
    std::mt19937 rng(5);
    const Ring ring = MakeRing(60, rng, 1.0, -2.7, -2.5);
    const std::vector<int> identity = Identity(ring);
    RingMapper mapper(ring, identity, &rng);
    LoopClosingOptions o = TestOptions();
    o.min_structure_inliers = min_structure;
    LoopCloser closer(o, 7, TrainOn(ring));
    mapping::Map map;
    int refused = 0;
    for (int k = 0; k < ring.num_keyframes; ++k) {
      const LoopResult r = closer.Process(&map, mapper.Add(&map, k));
      if (r.closed) break;
      if (r.reason.find("< min_structure_inliers 10") != std::string::npos) {
        ++refused;
        EXPECT_GE(r.pose_inliers, o.min_pose_inliers);
        EXPECT_EQ(r.structure_inliers, 0);
      }
    }
    if (min_structure > 0) {
      EXPECT_GT(refused, 0);
      EXPECT_EQ(closer.loops_closed(), 0);
    } else {
      EXPECT_EQ(closer.loops_closed(), 1) << "the road-only ring must close on bearings alone, else the test proves nothing";
    }
  }
}

TEST(LoopCloser, RejectsSimilarLookingWrongPlace) {
  std::mt19937 rng(11);
  const Ring ring = MakeRing(60, rng);
  // Points near the start of the ring swap appearances on the revisit: the
  // same words, but in another geometry (repeated facades).
  const Eigen::Vector3d start = ring.truth[0].Inverse().translation;
  std::vector<int> near;
  for (size_t j = 0; j < ring.points.size(); ++j) {
    if ((ring.points[j] - start).norm() < 30) near.push_back(static_cast<int>(j));
  }
  std::vector<int> order = near;
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<int> first_pass(ring.points.size()), revisit(ring.points.size());
  std::iota(first_pass.begin(), first_pass.end(), 0);
  revisit = first_pass;
  for (size_t i = 0; i < order.size(); ++i) revisit[order[i]] = order[(i + 1) % order.size()];

  RingMapper mapper(ring, first_pass, &rng);
  LoopCloser closer(TestOptions(), 7, TrainOn(ring));
  mapping::Map map;
  int detected = 0;
  for (int k = 0; k < ring.num_keyframes; ++k) {
    // The second half sees the swapped appearance (only near the start does it differ).
    if (k == ring.num_keyframes / 2) mapper.set_descriptor_of(revisit);
    const KeyframeId id = mapper.Add(&map, k);
    const LoopResult r = closer.Process(&map, id);
    EXPECT_FALSE(r.closed) << "false loop at keyframe " << k << " with " << r.candidate;
    detected += r.detected ? 1 : 0;
  }
  EXPECT_GT(detected, 0) << "the wrong place was never even a consistent candidate: the test proves nothing";
  EXPECT_EQ(closer.loops_closed(), 0);
}

// A spatial candidate without a 3D-3D hypothesis (min_matches set out of
// reach): with from_pose_prior the projection check starts from the current,
// drifted estimate and still accepts the true place with a near-exact
// transform; without it the candidate is rejected.
TEST(LoopCloser, VerifiesFromThePoseEstimate) {
  std::mt19937 rng(5);
  const Ring ring = MakeRing(60, rng, 0.5);  // ~2.3 deg, ~0.9 m of drift at the end
  const std::vector<int> identity = Identity(ring);
  RingMapper mapper(ring, identity, &rng);
  const Vocabulary vocabulary = TrainOn(ring);
  mapping::Map map;
  std::vector<KeyframeId> ids;
  for (int k = 0; k < ring.num_keyframes; ++k) ids.push_back(mapper.Add(&map, k));
  const KeyframeId query = ids.back(), candidate = ids.front();

  LoopClosingOptions o = TestOptions();
  o.min_matches = 100000;  // the 3D-3D stage never proposes
  BowVector bow;
  FeatureVector features;
  vocabulary.Transform(DescriptorsFromMat(map.keyframe(query).descriptors), &bow, &features,
                       o.direct_index_levels_up);
  const LoopVerification without = VerifyLoopCandidate(map, vocabulary, query, features, candidate, o, 7, false);
  EXPECT_FALSE(without.accepted);
  const LoopVerification with = VerifyLoopCandidate(map, vocabulary, query, features, candidate, o, 7, true);
  ASSERT_TRUE(with.accepted) << with.reason;
  EXPECT_GE(with.pose_inliers, o.min_pose_inliers);
  // candidate_from_query against the truth seen through the candidate's drift.
  const Rigid3d est(with.candidate_from_query.rotation, with.candidate_from_query.translation);
  const Rigid3d truth = ring.truth[0] * ring.truth[ring.num_keyframes - 1].Inverse();
  EXPECT_LT((est.Inverse() * truth).translation.norm(), 0.05);
  EXPECT_LT(geometry::RotationDistanceDeg(est, truth), 0.2);
  // ... where the estimate it started from was far off.
  const Rigid3d prior = map.keyframe(candidate).cam_from_world * map.keyframe(query).cam_from_world.Inverse();
  EXPECT_GT((prior.Inverse() * truth).translation.norm(), 0.3);
}

// Timing on a large ring: HDPV_LOOP_RING_KEYFRAMES=1000 (skipped otherwise);
// HDPV_LOOP_RING_PLAIN=1 turns off the bound and the spread start (ORB-SLAM's
// essential graph over every keyframe, from the propagated correction);
// HDPV_LOOP_RING_KEEP_EVERY=N sets pose_graph.keep_every.
TEST(LoopCloser, LargeRingTiming) {
  const char* env = std::getenv("HDPV_LOOP_RING_KEYFRAMES");
  if (env == nullptr) GTEST_SKIP() << "set HDPV_LOOP_RING_KEYFRAMES";
  std::mt19937 rng(5);
  const Ring ring = MakeRing(std::atoi(env), rng);
  const std::vector<int> identity = Identity(ring);
  RingMapper mapper(ring, identity, &rng);
  LoopClosingOptions o = TestOptions();
  if (std::getenv("HDPV_LOOP_RING_PLAIN") != nullptr) {
    o.pose_graph.bound_to_loop = false;
    o.pose_graph.distribute_correction = false;
  }
  if (const char* keep = std::getenv("HDPV_LOOP_RING_KEEP_EVERY")) o.pose_graph.keep_every = std::atoi(keep);
  LoopCloser closer(o, 7, TrainOn(ring));
  mapping::Map map;
  std::vector<KeyframeId> ids;
  double max_other = 0;
  for (int k = 0; k < ring.num_keyframes; ++k) {
    ids.push_back(mapper.Add(&map, k));
    const LoopResult r = closer.Process(&map, ids.back());
    if (r.closed) {
      std::printf("ring %d keyframes: closed at %d with %u, %d inliers, scale %.4f, total %.3f s, pose graph %.3f s "
                  "(%d vertices, %d fixed, %d edges, %d iterations, final cost %.3g), BA %.3f s; max error %.3f m; "
                  "other keyframes <= %.4f s\n",
                  ring.num_keyframes, k, closed_candidate(r), r.inliers, r.scale, r.time_s, r.pose_graph_s,
                  r.graph_vertices, r.graph_fixed, r.graph_edges, r.graph_iterations, r.graph_final_cost, r.ba_s,
                  MaxCentreError(map, ring, ids), max_other);
      EXPECT_TRUE(r.graph_usable);
      return;
    }
    max_other = std::max(max_other, r.time_s);
  }
  ADD_FAILURE() << "no loop closed";
}

// A hand-made loop from the ring's last keyframe to a candidate part-way
// round (the true relative pose), applied by CorrectLoop without the loop BA.
struct BoundedCase {
  mapping::Map before, after;
  std::vector<KeyframeId> ids;
  LoopVerification loop;
  LoopCorrectionStats stats;
};
BoundedCase CorrectPartOfRing(const Ring& ring, RingMapper* mapper, int candidate_index, bool bounded,
                              bool distribute, int keep_every = 1) {
  BoundedCase c;
  for (int k = 0; k < ring.num_keyframes; ++k) c.ids.push_back(mapper->Add(&c.before, k));
  c.loop.accepted = true;
  c.loop.candidate = c.ids[candidate_index];
  const Rigid3d truth_c_from_q = ring.truth[candidate_index] * ring.truth.back().Inverse();
  c.loop.candidate_from_query = geometry::Sim3d(truth_c_from_q);
  LoopClosingOptions o = TestOptions();
  o.loop_ba = false;
  o.pose_graph.bound_to_loop = bounded;
  o.pose_graph.distribute_correction = distribute;
  o.pose_graph.keep_every = keep_every;
  c.after = c.before;
  c.stats = CorrectLoop(&c.after, c.ids.back(), c.loop, o);
  return c;
}

// The same ring mapped twice (same seeds) and the same loop corrected with two
// sets of options, to compare them.
struct CorrectionOptions {
  bool bounded = false, distribute = true;
  int keep_every = 1;
};
std::pair<BoundedCase, BoundedCase> CorrectRingTwice(const Ring& ring, int candidate_index, CorrectionOptions a,
                                                     CorrectionOptions b) {
  std::mt19937 map_rng_a(9), map_rng_b(9);
  RingMapper mapper_a(ring, Identity(ring), &map_rng_a), mapper_b(ring, Identity(ring), &map_rng_b);
  BoundedCase first = CorrectPartOfRing(ring, &mapper_a, candidate_index, a.bounded, a.distribute, a.keep_every);
  BoundedCase second = CorrectPartOfRing(ring, &mapper_b, candidate_index, b.bounded, b.distribute, b.keep_every);
  return {std::move(first), std::move(second)};
}

// The bound: keyframes older than the candidate keep their poses to the bit,
// those an edge reaches are fixed vertices, and the loop's own keyframes end
// up where the unbounded solve puts them. (One loop edge and no fusion: the
// correction itself is ClosesDriftedRingAndFusesLandmarks' subject.)
TEST(LoopCloser, BoundedCorrectionLeavesOlderKeyframesAlone) {
  const int cand = 30;
  std::mt19937 rng(5);
  const Ring ring = MakeRing(60, rng);
  const auto [bounded, full] = CorrectRingTwice(ring, cand, {true, true, 1}, {false, true, 1});
  ASSERT_TRUE(bounded.stats.graph_usable);
  ASSERT_TRUE(full.stats.graph_usable);
  const int since = ring.num_keyframes - 1 - cand;
  EXPECT_EQ(full.stats.graph_vertices, ring.num_keyframes);
  EXPECT_EQ(full.stats.graph_fixed, 1);
  EXPECT_GT(bounded.stats.graph_fixed, 1);  // the candidate and its older neighbours
  EXPECT_EQ(bounded.stats.graph_vertices - bounded.stats.graph_fixed, since);
  EXPECT_LT(bounded.stats.graph_vertices, ring.num_keyframes - 10);
  double older_moved_full = 0, loop_disagreement = 0;
  for (int k = 0; k < ring.num_keyframes; ++k) {
    const Rigid3d& b = bounded.after.keyframe(bounded.ids[k]).cam_from_world;
    const Rigid3d& f = full.after.keyframe(full.ids[k]).cam_from_world;
    const Rigid3d& old = bounded.before.keyframe(bounded.ids[k]).cam_from_world;
    if (k <= cand) {
      EXPECT_EQ(b.translation, old.translation) << k;
      EXPECT_EQ(b.rotation.coeffs(), old.rotation.coeffs()) << k;
      older_moved_full = std::max(older_moved_full, (f.Inverse().translation - old.Inverse().translation).norm());
    } else {
      loop_disagreement = std::max(loop_disagreement, (b.Inverse().translation - f.Inverse().translation).norm());
    }
  }
  EXPECT_GT(older_moved_full, 1e-4) << "the unbounded solve must move older keyframes, else the test proves nothing";
  EXPECT_LT(loop_disagreement, 0.1);
}

// keep_every: under a third of the vertices and an eighth of the edges; the
// loop is still corrected, and every keyframe, kept or interpolated, lands
// near the full graph's solution. Not on it: edges that span more keyframes
// trade rotation against translation differently, and on this ring the
// coarse graph ends further from the truth (max 3.57 m against 2.71 m, from
// 6.33 m; docs/loop_closing.md "Cost").
TEST(LoopCloser, CoarseGraphFollowsTheFullOne) {
  std::mt19937 rng(5);
  const Ring ring = MakeRing(200, rng);
  const auto [coarse, full] = CorrectRingTwice(ring, 20, {false, true, 4}, {false, true, 1});
  ASSERT_TRUE(coarse.stats.graph_usable);
  ASSERT_TRUE(full.stats.graph_usable);
  EXPECT_EQ(full.stats.graph_vertices, ring.num_keyframes);
  EXPECT_LT(coarse.stats.graph_vertices, ring.num_keyframes / 3);
  EXPECT_LT(coarse.stats.graph_edges, full.stats.graph_edges / 7);
  double moved = 0, disagreement = 0, step = 0, step_full = 0;
  Eigen::Vector3d previous_offset = Eigen::Vector3d::Zero(), previous_full = Eigen::Vector3d::Zero();
  for (int k = 0; k < ring.num_keyframes; ++k) {
    const Eigen::Vector3d c = coarse.after.keyframe(coarse.ids[k]).CentreInWorld();
    const Eigen::Vector3d f = full.after.keyframe(full.ids[k]).CentreInWorld();
    const Eigen::Vector3d old = full.before.keyframe(full.ids[k]).CentreInWorld();
    moved = std::max(moved, (f - old).norm());
    disagreement = std::max(disagreement, (c - f).norm());
    // Interpolated keyframes follow their kept neighbours smoothly: the
    // correction changes little from one keyframe to the next.
    const Eigen::Vector3d offset = c - coarse.before.keyframe(coarse.ids[k]).CentreInWorld();
    if (k > 0) step = std::max(step, (offset - previous_offset).norm());
    if (k > 0) step_full = std::max(step_full, (f - old - previous_full).norm());
    previous_offset = offset;
    previous_full = f - old;
  }
  const double before = MaxCentreError(full.before, ring, full.ids);
  const double after_full = MaxCentreError(full.after, ring, full.ids);
  const double after_coarse = MaxCentreError(coarse.after, ring, coarse.ids);
  std::printf("coarse graph: %d of %d vertices, %d of %d edges; the full graph moved keyframes up to %.3f m, the "
              "coarse one lands within %.3f m of it; max error to the truth %.3f m before, %.3f full, %.3f coarse; "
              "largest change of the correction between neighbours %.4f m (full graph %.4f m)\n",
              coarse.stats.graph_vertices, full.stats.graph_vertices, coarse.stats.graph_edges,
              full.stats.graph_edges, moved, disagreement, before, after_full, after_coarse, step, step_full);
  EXPECT_GT(moved, 1.0) << "the loop must correct metres, else the test proves nothing";
  EXPECT_LT(disagreement, 0.25 * moved);
  EXPECT_LT(after_coarse, 0.6 * before);
  EXPECT_LT(step, 2 * step_full);
}

// Every landmark moves with its reference keyframe: seen from it, its
// bearing is unchanged (the pose graph's scale only changes its range).
TEST(LoopCloser, CorrectedLandmarksKeepTheirBearingInTheirKeyframe) {
  for (const bool distribute : {true, false}) {
    std::mt19937 rng(5), map_rng(9);
    const Ring ring = MakeRing(60, rng);
    RingMapper mapper(ring, Identity(ring), &map_rng);
    const BoundedCase c = CorrectPartOfRing(ring, &mapper, 30, true, distribute);
    ASSERT_TRUE(c.stats.graph_usable);
    std::unordered_set<KeyframeId> connected{c.ids.back()};
    for (const auto& [n, w] : c.before.Covisible(c.ids.back())) connected.insert(n);
    int checked = 0;
    double worst = 0;
    for (const auto& [lid, lm] : c.before.landmarks()) {
      if (lm.observations.empty()) continue;
      bool seen_by_connected = false;
      for (const auto& o : lm.observations) seen_by_connected = seen_by_connected || connected.count(o.keyframe);
      if (seen_by_connected) continue;  // its reference is the first connected keyframe instead
      const KeyframeId r = lm.observations.front().keyframe;
      const Eigen::Vector3d old_dir = (c.before.keyframe(r).cam_from_world * lm.p_in_world).normalized();
      const Eigen::Vector3d new_dir =
          (c.after.keyframe(r).cam_from_world * c.after.landmark(lid).p_in_world).normalized();
      worst = std::max(worst, (new_dir - old_dir).norm());
      ++checked;
    }
    EXPECT_GT(checked, 100);
    EXPECT_LT(worst, 1e-9) << (distribute ? "distributed" : "plain") << " start";
  }
}

// The spread start: the solve begins far closer to the minimum than from the
// propagated correction alone, and reaches the same one. (The ring's drift
// grows as one rigid motion, the spread's own model, so how much closer is
// the best case; the same minimum is the point.)
TEST(LoopCloser, DistributedStartBeginsCloserToTheMinimum) {
  std::mt19937 rng(5);
  const Ring ring = MakeRing(60, rng);
  const auto [spread, plain] = CorrectRingTwice(ring, 10, {true, true, 1}, {true, false, 1});
  ASSERT_TRUE(spread.stats.graph_usable);
  ASSERT_TRUE(plain.stats.graph_usable);
  std::printf("initial cost %.4g (spread) vs %.4g (plain); final %.4g vs %.4g; %d vs %d iterations\n",
              spread.stats.graph_initial_cost, plain.stats.graph_initial_cost, spread.stats.graph_final_cost,
              plain.stats.graph_final_cost, spread.stats.graph_iterations, plain.stats.graph_iterations);
  EXPECT_LT(spread.stats.graph_initial_cost, 0.2 * plain.stats.graph_initial_cost);
  EXPECT_NEAR(spread.stats.graph_final_cost, plain.stats.graph_final_cost, 0.05 * plain.stats.graph_final_cost + 1e-9);
  double worst = 0;
  for (size_t k = 0; k < spread.ids.size(); ++k) {
    worst = std::max(worst, (spread.after.keyframe(spread.ids[k]).CentreInWorld() -
                             plain.after.keyframe(plain.ids[k]).CentreInWorld()).norm());
  }
  EXPECT_LT(worst, 0.05);
}

// Timing of a bounded correction: a loop over the last HDPV_LOOP_RING_SPAN
// keyframes of a HDPV_LOOP_RING_KEYFRAMES ring (skipped unless both are set).
TEST(LoopCloser, LargeRingBoundedCorrectionTiming) {
  const char* n_env = std::getenv("HDPV_LOOP_RING_KEYFRAMES");
  const char* span_env = std::getenv("HDPV_LOOP_RING_SPAN");
  if (n_env == nullptr || span_env == nullptr) GTEST_SKIP() << "set HDPV_LOOP_RING_KEYFRAMES and HDPV_LOOP_RING_SPAN";
  std::mt19937 rng(5), map_rng(9);
  const Ring ring = MakeRing(std::atoi(n_env), rng);
  RingMapper mapper(ring, Identity(ring), &map_rng);
  const int cand = ring.num_keyframes - 1 - std::atoi(span_env);
  ASSERT_GE(cand, 0);
  const BoundedCase c = CorrectPartOfRing(ring, &mapper, cand, true, true);
  std::printf("ring %d keyframes, loop over the last %d: pose graph %.3f s (%d vertices, %d fixed, %d edges, %d "
              "iterations)\n",
              ring.num_keyframes, ring.num_keyframes - 1 - cand, c.stats.pose_graph_s, c.stats.graph_vertices,
              c.stats.graph_fixed, c.stats.graph_edges, c.stats.graph_iterations);
  EXPECT_TRUE(c.stats.graph_usable);
}

TEST(LoopCloser, DisabledAndEmptyDatabase) {
  std::mt19937 rng(3);
  const Ring ring = MakeRing(20, rng);
  const std::vector<int> identity = Identity(ring);
  RingMapper mapper(ring, identity, &rng);
  mapping::Map map;
  const KeyframeId k0 = mapper.Add(&map, 0);

  LoopClosingOptions off = TestOptions();
  off.enabled = false;
  off.vocabulary = "/nonexistent/vocabulary.voc";  // not loaded when disabled
  LoopCloser disabled(off, 1);
  const LoopResult r0 = disabled.Process(&map, k0);
  EXPECT_FALSE(r0.detected);
  EXPECT_FALSE(r0.closed);
  EXPECT_EQ(r0.reason, "disabled");
  EXPECT_EQ(disabled.Bow(k0), nullptr);

  LoopCloser closer(TestOptions(), 1, TrainOn(ring));
  const LoopResult r1 = closer.Process(&map, k0);
  EXPECT_FALSE(r1.detected);
  EXPECT_EQ(r1.reason, "empty database");
  ASSERT_NE(closer.Bow(k0), nullptr);
  EXPECT_FALSE(closer.Bow(k0)->empty());
  double sum = 0;
  for (const BowEntry& e : *closer.Bow(k0)) sum += e.weight;
  EXPECT_NEAR(sum, 1.0, 1e-9);
  // A second, covisible and recent keyframe: no candidate.
  const LoopResult r2 = closer.Process(&map, mapper.Add(&map, 1));
  EXPECT_FALSE(r2.detected);
  EXPECT_EQ(r2.candidates, 0);
  EXPECT_THROW(closer.Process(&map, KeyframeId(99)), ContractError);
}

TEST(LoopCloser, VocabularyErrorsNameTheFile) {
  LoopClosingOptions o;
  o.vocabulary = "/nonexistent/dir/vocab.voc";
  try {
    LoopCloser closer(o, 1);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/vocab.voc"), std::string::npos) << e.what();
  }
  o.ransac.min_inliers = 0;
  EXPECT_THROW(o.Check(), core::OptionError);
}

TEST(LoopCloser, CommittedVocabularyLoads) {
  if (!std::filesystem::exists(DefaultVocabularyPath())) GTEST_SKIP() << DefaultVocabularyPath();
  LoopCloser closer(LoopClosingOptions(), 1);
  EXPECT_GT(closer.vocabulary().NumWords(), 1000);
}

}  // namespace
}  // namespace hdpv::loop
