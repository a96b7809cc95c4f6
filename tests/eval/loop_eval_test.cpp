// Loop-closure evaluation on hand-made ground truth: a 40 x 30 m block driven
// twice (same-direction revisit), then back along its first street in the
// opposite direction.
#include "hdpv/eval/loop_eval.h"

#include <gtest/gtest.h>

#include <cmath>

namespace hdpv::eval {
namespace {

// Camera x forward, z up; heading = yaw about z.
geometry::Rigid3d Pose(double x, double y, double heading) {
  return geometry::Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitZ())),
                           Eigen::Vector3d(x, y, 0));
}

// 1 m steps around the block (counter-clockwise), `laps` times, then
// `back_m` metres back along the first street (x from 0 towards -...).
std::vector<geometry::Rigid3d> Route(int laps, int back_m) {
  std::vector<geometry::Rigid3d> p;
  for (int lap = 0; lap < laps; ++lap) {
    for (int i = 0; i < 40; ++i) p.push_back(Pose(i, 0, 0));
    for (int i = 0; i < 30; ++i) p.push_back(Pose(40, i, M_PI / 2));
    for (int i = 0; i < 40; ++i) p.push_back(Pose(40 - i, 30, M_PI));
    for (int i = 0; i < 30; ++i) p.push_back(Pose(0, 30 - i, -M_PI / 2));
  }
  // Turn around at the start and drive the first street backwards.
  for (int i = 0; i < back_m; ++i) p.push_back(Pose(39 - i, 0.5, M_PI));
  return p;
}

TEST(LoopEval, FindsSameAndOppositeRevisits) {
  const auto gt = Route(2, 30);
  const LoopEvalResult r = EvaluateLoops(gt, {}, LoopEvalOptions{});
  // Lap 2 revisits lap 1 all around (one event); the backward drive revisits
  // the first street of lap 2... and lap 1, in the opposite direction.
  ASSERT_EQ(r.events.size(), 2u);
  EXPECT_EQ(r.events[0].kind, RevisitKind::kSame);
  EXPECT_EQ(r.events[0].first_frame, 140);
  EXPECT_EQ(r.events[0].last_frame, 279);
  EXPECT_EQ(r.events[1].kind, RevisitKind::kOpposite);
  EXPECT_EQ(r.events[1].first_frame, 280);
  EXPECT_EQ(r.Events(RevisitKind::kSame), 1);
  EXPECT_EQ(r.EventsClosed(RevisitKind::kSame), 0);
  EXPECT_TRUE(r.closures.empty());
}

TEST(LoopEval, RightClosureClosesItsEventWrongOneIsFalse) {
  const auto gt = Route(2, 0);
  const int query = 150, candidate = 10;  // same place, one lap apart
  LoopAttempt right;
  right.query_frame = query;
  right.candidate_frame = candidate;
  right.closed = true;
  right.candidate_from_query = gt[candidate].Inverse() * gt[query];  // exact
  LoopAttempt rejected = right;
  rejected.closed = false;
  rejected.candidate_frame = 60;  // ignored: not closed

  LoopEvalResult r = EvaluateLoops(gt, {right, rejected}, LoopEvalOptions{});
  ASSERT_EQ(r.closures.size(), 1u);
  EXPECT_FALSE(r.closures[0].is_false);
  EXPECT_NEAR(r.closures[0].translation_error_m, 0.0, 1e-12);
  EXPECT_NEAR(r.closures[0].gt_distance_m, 0.0, 1e-12);
  EXPECT_EQ(r.EventsClosed(RevisitKind::kSame), 1);
  EXPECT_EQ(r.FalseClosures(), 0);

  // The same place with a transform 1.5 m off is a false closure and closes nothing.
  LoopAttempt off = right;
  off.candidate_from_query.translation += Eigen::Vector3d(1.5, 0, 0);
  r = EvaluateLoops(gt, {off}, LoopEvalOptions{});
  EXPECT_EQ(r.FalseClosures(), 1);
  EXPECT_EQ(r.EventsClosed(RevisitKind::kSame), 0);
  // ... and 5 deg off in rotation too.
  LoopAttempt turned = right;
  turned.candidate_from_query.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(5 * M_PI / 180, Eigen::Vector3d::UnitZ())) * turned.candidate_from_query.rotation;
  EXPECT_EQ(EvaluateLoops(gt, {turned}, LoopEvalOptions{}).FalseClosures(), 1);
}

TEST(LoopEval, NoRevisitOnAStraightRoad) {
  std::vector<geometry::Rigid3d> gt;
  for (int i = 0; i < 300; ++i) gt.push_back(Pose(i * 0.8, 0, 0));
  EXPECT_TRUE(EvaluateLoops(gt, {}, LoopEvalOptions{}).events.empty());
  // A vehicle standing still for a long time is not a revisit either (path gap).
  std::vector<geometry::Rigid3d> stop(200, Pose(5, 5, 0));
  EXPECT_TRUE(EvaluateLoops(stop, {}, LoopEvalOptions{}).events.empty());
}

// A street driven east, crossed at x = 50 by a later southbound street, then
// driven back west in the opposite lane (1.8 m off) through that crossing:
// one opposite revisit to x = 0, though the southbound street is the nearest
// earlier pass around x = 50 (seqD and seqD21 have this layout).
TEST(LoopEval, OppositeRevisitThroughAnIntersectionIsOneEvent) {
  std::vector<geometry::Rigid3d> gt;
  auto drive = [&](Eigen::Vector2d from, Eigen::Vector2d to) {
    const Eigen::Vector2d d = to - from;
    const int steps = static_cast<int>(std::lround(d.norm()));
    for (int i = 0; i < steps; ++i) {
      const Eigen::Vector2d p = from + d * (static_cast<double>(i) / steps);
      gt.push_back(Pose(p.x(), p.y(), std::atan2(d.y(), d.x())));
    }
  };
  drive({0, 0}, {100, 0});       // the street, eastbound
  drive({100, 0}, {100, 50});
  drive({100, 50}, {50, 50});
  drive({50, 50}, {50, -50});    // southbound across it at x = 50: a crossing revisit
  drive({50, -50}, {200, -50});
  drive({200, -50}, {200, 1.8});
  const int back = static_cast<int>(gt.size());
  drive({200, 1.8}, {0, 1.8});   // back west along the street
  const LoopEvalResult r = EvaluateLoops(gt, {}, LoopEvalOptions{});
  ASSERT_EQ(r.Events(RevisitKind::kOpposite), 1);
  for (const RevisitEvent& e : r.events) {
    if (e.kind != RevisitKind::kOpposite) continue;
    // From where the street's end (99, 0) comes within 5 m: x <= 103.7.
    EXPECT_LE(gt[e.first_frame].translation.x(), 103.7);
    EXPECT_GE(gt[e.first_frame].translation.x(), 102.0);
    EXPECT_EQ(e.last_frame, static_cast<int>(gt.size()) - 1);
    EXPECT_GT(e.first_frame, back);
  }
  // The southbound pass across the street is a crossing event of its own.
  EXPECT_GE(r.Events(RevisitKind::kCrossing), 1);
}

TEST(LoopEval, BadInput) {
  LoopEvalOptions o;
  o.revisit_radius_m = 0;
  EXPECT_THROW(o.Check(), core::OptionError);
  LoopAttempt a;
  a.closed = true;
  a.query_frame = 5;
  EXPECT_THROW(EvaluateLoops(std::vector<geometry::Rigid3d>(3), {a}, LoopEvalOptions{}), ContractError);
}

TEST(LoopEval, JsonHasCounts) {
  const std::string j = ToJson(EvaluateLoops(Route(2, 0), {}, LoopEvalOptions{}));
  EXPECT_NE(j.find("\"revisits_same\": 1"), std::string::npos) << j;
  EXPECT_NE(j.find("\"closures_false\": 0"), std::string::npos) << j;
  EXPECT_NE(j.find("\"revisits_same_reobserved\": 0"), std::string::npos) << j;
}

}  // namespace
}  // namespace hdpv::eval
