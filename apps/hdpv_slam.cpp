// hdpv_slam: runs HDPV-SLAM on a YUTO-layout sequence.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>

#include "hdpv/core/error.h"
#include "hdpv/core/memory.h"
#include "hdpv/pipeline/run.h"

int main(int argc, char** argv) {
  hdpv::core::KeepFreedMemory();
  CLI::App app{
      "hdpv_slam: Hybrid Depth-augmented Panoramic Visual SLAM on a YUTO-layout sequence.\n"
      "Writes trajectory_tum.txt, keyframes_tum.txt, map.ply, config_effective.yaml, run.log,\n"
      "lost_frames.txt and, with ground truth, metrics.json and report.html into --output."};
  std::string config, dataset, output, log_level;
  std::vector<std::string> sets;
  bool overwrite = false, quiet = false;
  app.add_option("--config", config, "YAML configuration (see config/)")->required();
  app.add_option("--dataset", dataset, "sequence folder (overrides dataset.path)");
  app.add_option("--output", output, "output folder (default: runs/<config name>)");
  app.add_option("--set", sets, "override a config key: section.key=value (repeatable)");
  app.add_flag("--overwrite", overwrite, "replace an existing non-empty output folder");
  app.add_flag("--quiet", quiet, "no progress line, warnings and errors only");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error (overrides log_level)");
  CLI11_PARSE(app, argc, argv);
  try {
    if (!dataset.empty()) sets.push_back("dataset.path=\"" + dataset + "\"");
    if (!log_level.empty()) sets.push_back("log_level=" + log_level);
    if (quiet) {
      sets.push_back("output.progress=false");
      if (log_level.empty()) sets.push_back("log_level=warn");
    }
    hdpv::pipeline::RunRequest req;
    // --dataset is relative to the working directory, not to the config file.
    req.options = hdpv::pipeline::LoadSlamOptions(config, sets);
    if (!dataset.empty()) req.options.dataset.path = dataset;
    req.output_dir = output.empty() ? "runs/" + std::filesystem::path(config).stem().string() : output;
    req.overwrite = overwrite;
    const auto s = hdpv::pipeline::RunSlam(req);
    std::printf("frames %zu  lost %zu  skipped %zu  keyframes %zu  map points %zu  %.1f s  %.1f fps\n", s.frames,
                s.frames_lost, s.frames_skipped, s.keyframes, s.map_points, s.wall_s, s.fps);
    if (s.has_metrics) {
      std::printf("ATE %.3f m  RTE %.3f %%  RRE %.5f deg/m\n", s.ate_rmse_m, s.rte_percent, s.rre_deg_per_m);
    }
    std::printf("outputs in %s\n", req.output_dir.string().c_str());
    return 0;
  } catch (const hdpv::InputError& e) {
    std::cerr << "hdpv_slam: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "hdpv_slam: internal error: " << e.what() << "\n";
    return 3;
  }
}
