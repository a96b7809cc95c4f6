#pragma once
// report.html: a self-contained page (inline SVG, no external files) with the
// top view of estimate vs ground truth, the translation error along the path,
// per-stage timings and the run's metrics.
#include <string>
#include <utility>
#include <vector>

#include "hdpv/eval/evaluate.h"
#include "hdpv/io/trajectory.h"

namespace hdpv::pipeline {

struct ReportInput {
  std::string title;
  io::Trajectory ground_truth;          // local frame
  io::Trajectory estimate_aligned;      // estimate after the ATE alignment
  eval::EvalResult evaluation;
  std::vector<std::pair<std::string, std::string>> metrics;  // name, value
  std::vector<std::pair<std::string, double>> stage_ms;      // stage, mean ms per frame
  std::string config_yaml;
  std::string ego_mask_jpeg_base64;  // the ego-vehicle mask over a frame (JPEG); empty: none
  std::string ego_mask_caption;
};

std::string RenderReportHtml(const ReportInput& input);

}  // namespace hdpv::pipeline
