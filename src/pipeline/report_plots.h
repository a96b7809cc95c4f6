#pragma once
// The plots of report.html, one function each; each returns "" when the run
// has nothing to draw in it (the page then says so and expects one plot less).
#include <string>

#include "hdpv/pipeline/report.h"

namespace hdpv::pipeline::report {

// The report's colours, shared by plots, legends and the snapshots' text.
inline constexpr const char* kLidarColour = "#1f5fd0";
inline constexpr const char* kDensifiedColour = "#5fb8f0";
inline constexpr const char* kTriangulatedColour = "#f08c14";
inline constexpr const char* kNoDepthColour = "#c8c8c8";
inline constexpr const char* kMovedColour = "#28be3c";
inline constexpr const char* kLoopColour = "#139a36";
inline constexpr const char* kRejectedColour = "#d62728";

// Estimate coloured by its error over the wide grey ground truth, keyframes,
// loops (accepted; rejected candidates hidden, class t-rej), start and end.
std::string TopView(const ReportInput& in);
// APE along the reference path with its RMSE / mean / median and the closed loops.
std::string ErrorAlongPath(const ReportInput& in);
// Box plots of the KITTI sub-trajectory errors per length: RTE (%) or RRE (deg/m).
std::string PerLength(const ReportInput& in, bool rotation);
// Per-frame plots (x = frame index).
std::string TrackingPlot(const ReportInput& in);
std::string DepthSourcePlot(const ReportInput& in);
std::string AssociationPlot(const ReportInput& in);
std::string StageTimePlot(const ReportInput& in);
// Map points by provenance, top view, with the trajectory.
std::string MapView(const ReportInput& in);

}  // namespace hdpv::pipeline::report
