#include "hdpv/pipeline/slam_system.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace hdpv::pipeline {
namespace {

geometry::Rigid3d Pose(double yaw, double x, double y) {
  return geometry::Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())),
                           Eigen::Vector3d(x, y, 0.5));
}

// Frames kept relative to a culled keyframe move to its parent with the same
// world pose, through a chain of culls; a later correction of the parent
// moves them with it. Frames of other keyframes are left alone.
TEST(RehangFrames, FramesFollowTheCulledKeyframesParent) {
  const geometry::Rigid3d parent_from_world = Pose(0.1, 1, 2);
  const geometry::Rigid3d mid_from_world = Pose(0.3, -4, 1);
  const geometry::Rigid3d culled_from_world = Pose(-0.2, 7, 3);
  const KeyframeId parent(1), mid(2), culled(3), other(4);
  std::vector<FrameRecord> records(4);
  const geometry::Rigid3d frame_from_world[3] = {Pose(0.5, 2, 2), Pose(-0.4, 3, -1), Pose(1.0, 0, 5)};
  for (int k = 0; k < 3; ++k) {
    records[k].reference = culled;
    records[k].cam_from_reference = frame_from_world[k] * culled_from_world.Inverse();
  }
  records[3].reference = other;
  records[3].cam_from_reference = Pose(0.2, 1, 1);

  // culled hangs from mid, which is culled next and hangs from parent.
  RehangFrames({culled, mid, culled_from_world * mid_from_world.Inverse()}, &records);
  RehangFrames({mid, parent, mid_from_world * parent_from_world.Inverse()}, &records);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(records[k].reference, parent);
    const geometry::Rigid3d back = records[k].cam_from_reference * parent_from_world;
    EXPECT_LT((back.translation - frame_from_world[k].translation).norm(), 1e-12);
    EXPECT_LT(back.rotation.angularDistance(frame_from_world[k].rotation), 1e-12);
  }
  EXPECT_EQ(records[3].reference, other);
  EXPECT_LT((records[3].cam_from_reference.translation - Pose(0.2, 1, 1).translation).norm(), 0.0 + 1e-15);
}

}  // namespace
}  // namespace hdpv::pipeline
