#include "hdpv/pipeline/options.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "hdpv/core/error.h"

namespace hdpv::pipeline {
namespace {

// A bad value in any nested section is named by its whole path, so that the
// user finds the key in the file (a section's Check() run without
// CheckSection once dropped the middle of the path).
TEST(SlamOptions, BadNestedValueNamesTheWholeKey) {
  const std::string config = (std::filesystem::path(HDPV_SOURCE_DIR) / "config" / "sample.yaml").string();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"loop_closing.pose_graph.keep_every=0", "loop_closing.pose_graph.keep_every"},
      {"loop_closing.pose_graph.covisibility_min_weight=0", "loop_closing.pose_graph.covisibility_min_weight"},
      {"loop_closing.pose_graph.solver.max_iterations=0", "loop_closing.pose_graph.solver.max_iterations"},
      {"loop_closing.ransac.min_inliers=1", "loop_closing.ransac.min_inliers"},
      {"loop_closing.ba.solver.max_iterations=0", "loop_closing.ba.solver.max_iterations"},
      {"mapping.local_ba.solver.chi2_threshold=0", "mapping.local_ba.solver.chi2_threshold"},
      {"mapping.points.triangulation.max_chi2=0", "mapping.points.triangulation.max_chi2"},
      {"evaluation.kitti.step_frames=0", "evaluation.kitti.step_frames"},
  };
  for (const auto& [set, key] : cases) {
    try {
      LoadSlamOptions(config, {set});
      ADD_FAILURE() << set << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key + ":"), std::string::npos) << set << " -> " << e.what();
    }
  }
  EXPECT_NO_THROW(LoadSlamOptions(config, {}));
}

}  // namespace
}  // namespace hdpv::pipeline
