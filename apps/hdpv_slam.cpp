// hdpv_slam: runs HDPV-SLAM on a YUTO-layout sequence.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>

#include "hdpv/core/error.h"
#include "hdpv/core/interrupt.h"
#include "hdpv/core/logging.h"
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
  bool overwrite = false, quiet = false, verbose = false;
  app.add_option("--config", config, "YAML configuration (see config/)")->required();
  app.add_option("--dataset", dataset, "sequence folder (overrides dataset.path)");
  app.add_option("--output", output, "output folder (default: runs/<config name>)");
  app.add_option("--set", sets, "override a config key: section.key=value (repeatable)");
  app.add_flag("--overwrite", overwrite, "replace an existing non-empty output folder");
  app.add_flag("--quiet", quiet, "no progress line: warnings and errors only");
  app.add_flag("--verbose", verbose,
               "the console also shows what run.log gets (per-frame and per-loop lines; console_log_level=trace)");
  app.add_option("--log-level", log_level, "run.log: trace, debug, info, warn, error (overrides log_level)");
  CLI11_PARSE(app, argc, argv);
  hdpv::core::InstallInterruptHandlers();
  // Until the run's own logger (console + run.log) is set up: the dataset's
  // and calibration's info lines reach run.log through the run, not stderr.
  hdpv::core::SetupLogging({"info", "", true, verbose ? "trace" : "warn"});
  try {
    if (!dataset.empty()) sets.push_back("dataset.path=\"" + dataset + "\"");
    if (!log_level.empty()) sets.push_back("log_level=" + log_level);
    if (quiet) sets.push_back("output.progress=false");
    if (verbose) sets.push_back("console_log_level=trace");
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
    std::printf("outputs in %s%s\n", req.output_dir.string().c_str(),
                s.has_metrics ? " (report.html, metrics.json, trajectory_tum.txt, run.log)" : "");
    return 0;
  } catch (const hdpv::core::Interrupted& e) {
    std::cerr << "hdpv_slam: " << e.what() << "; nothing written to the output folder (its staging folder removed)\n";
    return e.exit_code();
  } catch (const hdpv::InputError& e) {
    std::cerr << "hdpv_slam: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "hdpv_slam: internal error: " << e.what() << "\n";
    return 3;
  }
}
