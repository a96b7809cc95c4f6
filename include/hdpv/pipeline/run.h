#pragma once
// One hdpv_slam run: open the dataset (failing before any work on a bad
// layout), process every frame in order with a progress line, and write the
// outputs into a staged folder that is renamed into place when complete:
//   trajectory_tum.txt  keyframes_tum.txt  map.ply  config_effective.yaml
//   run.log  metrics.json (with ground truth)  report.html (with ground truth)
#include <filesystem>
#include <optional>
#include <string>

#include "hdpv/pipeline/checkpoint.h"
#include "hdpv/pipeline/options.h"

namespace hdpv::pipeline {

struct RunRequest {
  SlamOptions options;
  std::filesystem::path output_dir;
  bool overwrite = false;
  // Every this many frames, CheckpointFile(output_dir) is replaced (0: none).
  int checkpoint_every = 0;
  // Continue the interrupted run this checkpoint (ReadCheckpoint) holds;
  // options must be its configuration (ParseSlamOptions of
  // header.config_yaml; only log_level, console_log_level,
  // output.progress and threads may differ).
  std::optional<Checkpoint> resume;
};

struct RunSummary {
  size_t frames = 0, frames_lost = 0, frames_skipped = 0, keyframes = 0, map_points = 0;
  bool has_metrics = false;
  double ate_rmse_m = 0, rte_percent = 0, rre_deg_per_m = 0;
  double wall_s = 0, fps = 0;  // of the frames this process ran
  size_t resumed_at_frame = 0;  // first frame this process ran (0 unless resumed)
};

// Throws InputError / ConfigError on bad input; nothing is left in output_dir
// then. A run refuses to start over a checkpoint of an interrupted run for
// the same output_dir unless it resumes it or overwrite is set; a completed
// run removes the checkpoint folder.
RunSummary RunSlam(RunRequest request);

}  // namespace hdpv::pipeline
