// hdpv_slam: runs HDPV-SLAM on a YUTO-layout sequence.
#include <CLI/CLI.hpp>
#include <cmath>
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
  std::string config, dataset, output, log_level, resume;
  std::vector<std::string> sets;
  bool overwrite = false, quiet = false, verbose = false;
  int checkpoint_every = 0, threads = -1;
  app.add_option("--config", config, "YAML configuration (see config/); required unless --resume");
  app.add_option("--dataset", dataset, "sequence folder (overrides dataset.path)");
  app.add_option("--output", output, "output folder (default: runs/<config name>)");
  app.add_option("--set", sets, "override a config key: section.key=value (repeatable)");
  app.add_flag(
      "--overwrite", overwrite,
      "replace an existing non-empty output folder (and start over from an interrupted run's checkpoint)");
  app.add_flag("--quiet", quiet, "no progress line: warnings and errors only");
  app.add_flag(
      "--verbose", verbose,
      "the console also shows what run.log gets (per-frame and per-loop lines; console_log_level=trace)");
  app.add_option("--log-level", log_level, "run.log: trace, debug, info, warn, error (overrides log_level)");
  app.add_option("--threads", threads,
                 "threads (overrides threads: 0 = every core, 1 = one); same trajectory for any")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--checkpoint-every", checkpoint_every,
                 "every N frames, save the run's state to <output>.checkpoint/ (replaced each time; removed "
                 "when the run completes; 0: none)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--resume", resume,
                 "continue the interrupted run whose --output was DIR from its last checkpoint, with its own "
                 "configuration, to the same trajectory as an uninterrupted run")
      ->type_name("DIR");
  CLI11_PARSE(app, argc, argv);
  if (resume.empty() == config.empty()) {
    std::cerr << "hdpv_slam: error: give --config (a new run) or --resume DIR (an interrupted one)\n";
    return 2;
  }
  if (!resume.empty() && (!sets.empty() || !dataset.empty() || !output.empty())) {
    std::cerr
        << "hdpv_slam: error: --resume continues with the checkpoint's configuration, dataset and output; "
           "--set, --dataset and --output cannot change them\n";
    return 2;
  }
  hdpv::core::InstallInterruptHandlers();
  // Until the run's own logger (console + run.log) is set up: the dataset's
  // and calibration's info lines reach run.log through the run, not stderr.
  hdpv::core::SetupLogging({"info", "", true, verbose ? "trace" : "warn"});
  try {
    if (!dataset.empty()) sets.push_back("dataset.path=\"" + dataset + "\"");
    if (!log_level.empty()) sets.push_back("log_level=" + log_level);
    if (quiet) sets.push_back("output.progress=false");
    if (verbose) sets.push_back("console_log_level=trace");
    if (threads >= 0) sets.push_back("threads=" + std::to_string(threads));
    hdpv::pipeline::RunRequest req;
    if (!resume.empty()) {
      req.output_dir = resume;
      req.resume = hdpv::pipeline::ReadCheckpoint(hdpv::pipeline::CheckpointFile(resume));
      req.options =
          hdpv::pipeline::ParseSlamOptions(req.resume->header.config_yaml, req.resume->file.string(), sets);
    } else {
      // --dataset is relative to the working directory, not to the config file.
      req.options = hdpv::pipeline::LoadSlamOptions(config, sets);
      if (!dataset.empty()) req.options.dataset.path = dataset;
      req.output_dir = output.empty() ? "runs/" + std::filesystem::path(config).stem().string() : output;
    }
    req.overwrite = overwrite;
    req.checkpoint_every = checkpoint_every;
    output = req.output_dir.string();
    const auto s = hdpv::pipeline::RunSlam(std::move(req));
    std::printf("frames %zu  lost %zu  skipped %zu  keyframes %zu  map points %zu  %.1f s  %.1f fps\n",
                s.frames, s.frames_lost, s.frames_skipped, s.keyframes, s.map_points, s.wall_s, s.fps);
    if (s.has_metrics) {
      if (std::isfinite(s.rte_percent)) {
        std::printf("ATE %.3f m  RTE %.3f %%  RRE %.5f deg/m\n", s.ate_rmse_m, s.rte_percent, s.rre_deg_per_m);
      } else {
        // A route shorter than every sub-trajectory length has no RTE / RRE.
        std::printf("ATE %.3f m  RTE n/a  RRE n/a (the route is shorter than the shortest of "
                    "evaluation.kitti.lengths)\n",
                    s.ate_rmse_m);
      }
    }
    std::printf("outputs in %s%s\n", output.c_str(),
                s.has_metrics ? " (report.html, metrics.json, trajectory_tum.txt, run.log)" : "");
    return 0;
  } catch (const hdpv::core::Interrupted& e) {
    std::cerr << "hdpv_slam: " << e.what()
              << "; nothing written to the output folder (its staging folder removed)";
    const auto checkpoint = hdpv::pipeline::CheckpointFile(output);
    if (!output.empty() && std::filesystem::exists(checkpoint))
      std::cerr << "; " << checkpoint.string() << " kept: continue with hdpv_slam --resume " << output;
    std::cerr << "\n";
    return e.exit_code();
  } catch (const hdpv::InputError& e) {
    std::cerr << "hdpv_slam: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "hdpv_slam: internal error: " << e.what() << "\n";
    return 3;
  }
}
