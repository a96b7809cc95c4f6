#include "hdpv/pipeline/options.h"

#include <filesystem>
#include <utility>

namespace hdpv::pipeline {
using core::CheckSection;

void DepthStageOptions::Check() const {
  CheckSection("projection", projection);
  CheckSection("densifier", densifier);
  CheckSection("road", road);
}

void UpPriorOptions::Check() const {
  core::CheckOption(sigma_deg > 0, "sigma_deg", "must be > 0");
  core::CheckOption(world_up_keyframes >= 1, "world_up_keyframes", "must be >= 1");
  core::CheckOption(first_gate_deg > 0 && first_gate_deg <= 45, "first_gate_deg", "must be in (0, 45]");
  CheckSection("vertical", vertical);
}

void MappingStageOptions::Check() const {
  CheckSection("up_prior", up_prior);
  CheckSection("points", points);
  CheckSection("local_ba", local_ba);
  CheckSection("landmark_culling", landmark_culling);
  CheckSection("keyframe_culling", keyframe_culling);
  CheckSection("below_road", below_road);
  core::CheckOption(min_initial_landmarks >= 10, "min_initial_landmarks", "must be >= 10");
}

void SlamOptions::Check() const {
  for (const auto& [key, value] : {std::pair<const char*, const std::string&>{"log_level", log_level},
                                   {"console_log_level", console_log_level}}) {
    core::CheckOption(value == "trace" || value == "debug" || value == "info" || value == "warn" || value == "error",
                      key, "must be one of trace, debug, info, warn, error");
  }
  core::CheckOption(threads >= 0 && threads <= 1024, "threads", "must be in [0, 1024] (0: every core)");
  CheckSection("dataset", dataset);
  CheckSection("depth", depth);
  CheckSection("features", features);
  CheckSection("tracking", tracking);
  CheckSection("mapping", mapping);
  CheckSection("depth_association", depth_association);
  CheckSection("loop_closing", loop_closing);
  CheckSection("evaluation", evaluation);
  CheckSection("output", output);
  CheckSection("lidar_map", lidar_map);
}

SlamOptions LoadSlamOptions(const std::string& path, const std::vector<std::string>& overrides) {
  YAML::Node root = core::LoadYamlFile(path);
  for (const std::string& o : overrides) core::ApplyOverride(root, o);
  SlamOptions options;
  core::ReadOptions(root, path, options);
  // Relative paths in the config are relative to the config file's folder.
  const std::filesystem::path base = std::filesystem::path(path).parent_path();
  auto resolve = [&](std::string& p) {
    if (!p.empty() && std::filesystem::path(p).is_relative()) p = (base / p).lexically_normal().string();
  };
  resolve(options.dataset.path);
  resolve(options.features.mask_path);
  return options;
}

SlamOptions ParseSlamOptions(const std::string& yaml, const std::string& source,
                             const std::vector<std::string>& overrides) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ": " + e.what());
  }
  for (const std::string& o : overrides) core::ApplyOverride(root, o);
  SlamOptions options;
  core::ReadOptions(root, source, options);
  return options;
}

}  // namespace hdpv::pipeline
