#include "hdpv/pipeline/run.h"

#include <sys/resource.h>

#include <cmath>
#include <fstream>
#include <future>
#include <iomanip>
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "hdpv/core/binary_io.h"
#include "hdpv/core/fs.h"
#include "hdpv/core/interrupt.h"
#include "hdpv/core/logging.h"
#include "hdpv/core/progress.h"
#include "hdpv/eval/cloud_distance.h"
#include "hdpv/eval/evaluate.h"
#include "hdpv/eval/loop_eval.h"
#include "hdpv/io/trajectory.h"
#include "hdpv/pipeline/bad_input.h"
#include "hdpv/pipeline/checkpoint.h"
#include "hdpv/pipeline/ego_vehicle.h"
#include "hdpv/pipeline/frame_snapshot.h"
#include "hdpv/pipeline/lidar_map.h"
#include "hdpv/pipeline/report.h"
#include "hdpv/pipeline/run_output.h"
#include "hdpv/pipeline/slam_system.h"

namespace hdpv::pipeline {
namespace {

std::string Num(double v, int precision = 6) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s << std::setprecision(precision) << v;
  return s.str();
}

// A map coordinate as text: float precision (as before) in the local frame,
// millimetres in UTM (a float keeps only ~0.5 m at a northing of 4.8e6 m).
std::string Coordinate(double v) {
  if (std::abs(v) < 1e5) {
    std::ostringstream s;
    s << static_cast<float>(v);
    return s.str();
  }
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", v);
  return buf;
}

double PeakRssMb() {
  struct rusage u {};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;  // Linux: kilobytes
}

void WriteMapPly(const std::filesystem::path& path, const mapping::Map& map,
                 const geometry::Rigid3d& out_from_world, bool utm) {
  const char* type = utm ? "double" : "float";
  core::WriteFileAtomically(path, [&](std::ostream& out) {
    out << "ply\nformat ascii 1.0\ncomment hdpv map points; colour = provenance: blue = LiDAR depth, "
           "orange = triangulated, green = moved by depth association\n"
        << "element vertex " << map.NumLandmarks() << "\nproperty " << type << " x\nproperty " << type
        << " y\nproperty " << type << " z\nproperty uchar red\nproperty uchar green\n"
        << "property uchar blue\nproperty int observations\nend_header\n";
    for (const auto& [id, lm] : map.landmarks()) {
      int r = 40, g = 110, b = 230;
      if (lm.modified_by_depth)
        r = 40, g = 190, b = 60;
      else if (lm.origin == mapping::LandmarkOrigin::kTriangulation)
        r = 240, g = 140, b = 20;
      const Eigen::Vector3d p = utm ? Eigen::Vector3d(out_from_world * lm.p_in_world) : lm.p_in_world;
      out << Coordinate(p.x()) << " " << Coordinate(p.y()) << " " << Coordinate(p.z()) << " " << r << " " << g
          << " " << b << " " << lm.NumObservations() << "\n";
    }
  });
}

void WritePng(const std::filesystem::path& path, const cv::Mat& image) {
  std::vector<uchar> png;
  HDPV_CHECK(cv::imencode(".png", image, png), "PNG encoding failed");
  core::WriteFileAtomically(path, [&](std::ostream& o) {
    o.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  });
}

// The ego vehicle's pixels, found before tracking unless the user gave a
// mask (features.mask_path) or turned the search off: set as the features'
// mask and written as ego_mask.png.
cv::Mat EgoUsable(const EgoVehicle& ego) {
  cv::Mat usable;
  cv::bitwise_not(ego.mask.vehicle, usable);
  return usable;
}

std::optional<EgoVehicle> MaskEgoVehicle(const SlamOptions& options, const RunOutput& out, SlamSystem* slam) {
  if (!options.features.ego_mask.enabled || !options.features.mask_path.empty()) return std::nullopt;
  EgoVehicle ego = FindEgoVehicle(options.dataset, options.features.ego_mask);
  const cv::Mat usable = EgoUsable(ego);
  slam->SetFeatureMask(usable);
  WritePng(out.File("ego_mask.png"), usable);
  HDPV_LOG_INFO(
      "ego vehicle: {:.1f} % of the panorama masked ({} frames compared, {} static pixels, {:.1f} s); "
      "written to ego_mask.png (255 = usable, usable as features.mask_path)",
      100 * ego.mask.fraction, ego.mask.frames_used, ego.mask.static_pixels, ego.seconds);
  return ego;
}

io::Trajectory ToTrajectory(const std::vector<std::pair<double, geometry::Rigid3d>>& poses) {
  io::Trajectory t;
  for (const auto& [ts, p] : poses) t.push_back({ts, p});
  return t;
}

// Revisit events no closure fell into: did tracking re-observe the place?
// (An event keyframe shares >= min_shared landmarks with a keyframe around
// the place.)
void MarkReobserved(const mapping::Map& map, int min_shared, eval::LoopEvalResult* loops) {
  for (eval::RevisitEvent& e : loops->events) {
    if (e.closed) continue;
    const int place_last = e.place_frame + (e.last_frame - e.first_frame) + 10;
    for (const auto& [id, kf] : map.keyframes()) {
      const int f = static_cast<int>(kf.frame.value);
      if (f < e.first_frame || f > e.last_frame) continue;
      for (const auto& [other, w] : map.Covisible(id, min_shared)) {
        const int g = static_cast<int>(map.keyframe(other).frame.value);
        e.reobserved = e.reobserved || (g >= e.place_frame - 10 && g <= place_last);
      }
      if (e.reobserved) break;
    }
  }
}

// Where and how often TrackSequence writes checkpoints (every == 0: never).
struct CheckpointPlan {
  std::filesystem::path file;
  int every = 0;
  std::string config_yaml, dataset;
  std::filesystem::path run_log;
};

void SaveCheckpoint(const CheckpointPlan& plan, size_t next, const SlamSystem& slam, const BadInputLog& bad) {
  core::Stopwatch sw;
  core::FlushLogSinks();
  const CheckpointHeader header{
      plan.config_yaml, plan.dataset, next, plan.every, core::ReadBinaryFile(plan.run_log), bad.items()};
  const size_t bytes = WriteCheckpoint(plan.file, header, slam);
  HDPV_LOG_INFO("checkpoint of frames 0-{}: {} ({:.1f} MB, {:.2f} s)", next - 1, plan.file.string(),
                bytes / 1e6, sw.ElapsedMs() / 1000.0);
}

// One frame read and its features extracted (or why it could not be read).
struct LoadedFrame {
  std::optional<SlamSystem::PreparedFrame> prepared;
  std::string error;
};

LoadedFrame LoadFrame(const io::YutoDataset& dataset, const SlamSystem& slam, size_t i) {
  LoadedFrame l;
  core::Stopwatch sw;
  std::optional<io::Frame> frame = dataset.Load(i, &l.error);
  if (frame) l.prepared = slam.Prepare(std::move(*frame), sw.ElapsedMs());
  return l;
}

// Every frame of the recording from `start` through the SLAM system, in
// order, with the progress line; a frame that cannot be loaded is skipped and
// named. Checkpoints fall on frame counts, never on time. With prefetch, frame
// i + 1 is read and its features extracted on a second thread while frame i
// is tracked and mapped: a fixed schedule (one frame ahead, joined before
// frame i + 1 is processed), and what the second thread computes does not
// depend on the first's work, so the trajectory is the same with or without it.
void TrackSequence(const io::YutoDataset& dataset, bool show_progress, bool prefetch,
                   const core::Stopwatch& wall, size_t start, const CheckpointPlan& plan, SlamSystem* slam,
                   BadInputLog* bad) {
  core::Progress progress("hdpv_slam", dataset.size(), show_progress);
  slam->SetSnapshotFrames(SnapshotFrames(dataset.size()));
  slam->SetScanReader([&dataset](double from_s, double to_s, size_t max_scans) {
    std::vector<io::LidarScan> scans;
    const std::vector<size_t> between = dataset.ScansBetween(from_s, to_s);
    if (between.size() > max_scans) return scans;
    for (const size_t k : between) scans.push_back(io::ReadLidarScan(dataset.scan_path(k)));
    return scans;
  });
  const std::vector<double> stamps = dataset.Timestamps();
  auto load = [&dataset, slam](size_t i) { return LoadFrame(dataset, *slam, i); };
  std::future<LoadedFrame> next;
  if (prefetch && start < dataset.size()) next = std::async(std::launch::async, load, start);
  for (size_t i = start; i < dataset.size(); ++i) {
    core::ThrowIfInterrupted("before frame " + std::to_string(i) + " of " + std::to_string(dataset.size()));
    LoadedFrame loaded = prefetch ? next.get() : load(i);
    if (prefetch && i + 1 < dataset.size()) next = std::async(std::launch::async, load, i + 1);
    if (!loaded.prepared) {
      const std::string image = dataset.image_path(i).string();
      const std::string& error = loaded.error;
      bad->Add(image, error.rfind(image + ": ", 0) == 0 ? error.substr(image.size() + 2) : error);
      slam->SkipFrame(i, stamps[i]);
    } else {
      for (const io::LidarScan& scan : loaded.prepared->frame.scans) {
        if (scan.dropped_non_finite > 0)
          bad->Add(scan.path.string(), std::to_string(scan.dropped_non_finite) + " non-finite records of " +
                                           std::to_string(scan.dropped_non_finite + scan.points->size()) +
                                           " left out");
      }
      slam->ProcessFrame(std::move(*loaded.prepared));
      const SlamStats& st = slam->stats();
      std::ostringstream extra;
      extra << std::fixed << std::setprecision(1) << "kf " << slam->map().NumKeyframes() << " pts "
            << slam->map().NumLandmarks() << " lost " << st.frames_lost << " loops " << st.loops_closed
            << " fps " << (i + 1 - start) / std::max(1e-9, wall.ElapsedMs() / 1000.0);
      progress.Update(i + 1, extra.str());
    }
    if (plan.every > 0 && (i + 1) % plan.every == 0 && i + 1 < dataset.size())
      SaveCheckpoint(plan, i + 1, *slam, *bad);
  }
  progress.Finish();
}

// The configuration a checkpoint stores: paths made absolute, so that the
// resumed run finds its input from any working directory.
SlamOptions Absolute(SlamOptions o) {
  for (std::string* p : {&o.dataset.path, &o.features.mask_path})
    if (!p->empty()) *p = std::filesystem::absolute(*p).lexically_normal().string();
  return o;
}

// What the console, run.log and progress line show, and the thread count, change no result.
std::string ResultConfig(SlamOptions o) {
  const SlamOptions defaults;
  o.log_level = defaults.log_level;
  o.console_log_level = defaults.console_log_level;
  o.output.progress = defaults.output.progress;
  o.threads = defaults.threads;
  return core::WriteOptions(Absolute(o));
}

// Before any work: the checkpoint must be of this configuration and recording.
// `here` is DatasetFingerprint(dataset).
void CheckResumable(const Checkpoint& c, const SlamOptions& options, const io::YutoDataset& dataset,
                    const std::string& here) {
  const SlamOptions saved = ParseSlamOptions(c.header.config_yaml, c.file.string(), {});
  if (ResultConfig(saved) != ResultConfig(options))
    throw InputError(c.file.string() +
                     ": written with another configuration (resume takes the checkpoint's own)");
  if (c.header.dataset != here)
    throw InputError(c.file.string() + ": written for a recording of " + c.header.dataset + ", " +
                     options.dataset.path + " has " + here);
  if (c.header.next_frame == 0 || c.header.next_frame >= dataset.size())
    throw InputError(c.file.string() + ": corrupt: resumes at frame " + std::to_string(c.header.next_frame) +
                     " of " + std::to_string(dataset.size()));
}

// trajectory_tum.txt, keyframes_tum.txt, lost_frames.txt, map.ply, loops.csv.
// Into the output frame; the local frame is written as estimated, bit for bit.
io::Trajectory Moved(const std::optional<geometry::Rigid3d>& out_from_world, io::Trajectory t) {
  if (!out_from_world) return t;
  for (io::StampedPose& p : t) p.world_from_cam = *out_from_world * p.world_from_cam;
  return t;
}

// The frame trajectories and maps are written in (output.frame): the SLAM's
// own world, or UTM anchored at the first tracked frame's reference pose:
// utm_from_world = utm_from_cam(first) * world_from_cam(first)^-1.
std::optional<geometry::Rigid3d> OutputFromWorld(const SlamOptions& options, const io::YutoDataset& dataset,
                                                 const io::Trajectory& est) {
  if (options.output.frame != "utm" || est.empty()) return std::nullopt;
  const std::vector<double> stamps = dataset.Timestamps();
  const std::vector<geometry::Rigid3d> gt = dataset.GroundTruthPoses();
  const size_t i = static_cast<size_t>(std::lower_bound(stamps.begin(), stamps.end(), est.front().t - 1e-6) -
                                       stamps.begin());
  HDPV_CHECK(i < stamps.size() && std::abs(stamps[i] - est.front().t) < 1e-6,
             "first tracked frame not among the dataset's frames");
  const geometry::Rigid3d utm_from_cam(gt[i].rotation, gt[i].translation + dataset.origin_enh());
  return utm_from_cam * est.front().world_from_cam.Inverse();
}

void WriteTrajectoryFiles(const RunOutput& out, const SlamOptions& options, const SlamSystem& slam,
                          const io::Trajectory& est, const std::optional<geometry::Rigid3d>& out_from_world) {
  io::WriteTumTrajectory(out.File("trajectory_tum.txt"), Moved(out_from_world, est));
  if (options.output.write_kitti) {
    io::WriteKittiTrajectory(out.File("trajectory_kitti.txt"), Moved(out_from_world, est),
                             out.File("trajectory_kitti_times.txt"));
  }
  io::Trajectory kfs;
  for (const auto& [id, kf] : slam.map().keyframes()) kfs.push_back({kf.timestamp_s, kf.WorldFromCam()});
  io::WriteTumTrajectory(out.File("keyframes_tum.txt"), Moved(out_from_world, kfs));
  core::WriteFileAtomically(out.File("lost_frames.txt"), [&](std::ostream& o) {
    o << "# frame_index timestamp_s state (frames without a pose in trajectory_tum.txt)\n";
    for (const FrameRecord& r : slam.records()) {
      if (r.state == FrameState::kLost || r.state == FrameState::kSkipped) {
        o << r.id.value << " " << std::setprecision(16) << r.timestamp_s << " "
          << (r.state == FrameState::kLost ? "lost" : "skipped") << "\n";
      }
    }
  });
  if (options.output.write_map)
    WriteMapPly(out.File("map.ply"), slam.map(), out_from_world.value_or(geometry::Rigid3d()),
                out_from_world.has_value());
  if (options.loop_closing.enabled) {
    core::WriteFileAtomically(out.File("loops.csv"), [&](std::ostream& o) {
      o << "query_frame,candidate_frame,closed,bow_score,inliers_3d,pose_inliers,pose_matches,structure_"
           "inliers,"
           "scale,correction_m,graph_free,graph_fixed,graph_edges,graph_iterations,pose_graph_s,time_s,reason\n";
      for (const auto& l : slam.loop_records()) {
        o << l.query_frame << "," << l.candidate_frame << "," << (l.result.closed ? 1 : 0) << ","
          << Num(l.result.bow_score) << "," << l.result.inliers << "," << l.result.pose_inliers << ","
          << l.result.pose_matches << "," << l.result.structure_inliers << "," << Num(l.result.scale) << ","
          << Num(l.result.correction_m) << "," << (l.result.graph_vertices - l.result.graph_fixed) << ","
          << l.result.graph_fixed << "," << l.result.graph_edges << "," << l.result.graph_iterations << ","
          << Num(l.result.pose_graph_s) << "," << Num(l.result.time_s) << ",\"" << l.result.reason << "\"\n";
      }
    });
  }
}

// The estimate against the reference poses, when the sequence has them.
struct RunEvaluation {
  std::optional<eval::EvalResult> ev;
  io::Trajectory gt;
  std::optional<eval::LoopEvalResult> loops;  // with loop closing on
};

RunEvaluation EvaluateRun(const SlamOptions& options, const io::YutoDataset& dataset, const SlamSystem& slam,
                          const io::Trajectory& est) {
  RunEvaluation r;
  if (dataset.rows().empty() || est.size() < 3) return r;
  const std::vector<double> stamps = dataset.Timestamps();
  const auto gt_poses = dataset.GroundTruthPoses();
  for (size_t i = 0; i < gt_poses.size(); ++i) r.gt.push_back({stamps[i], gt_poses[i]});
  r.ev = eval::Evaluate(r.gt, est, eval::Pairing::kByTime, options.evaluation);
  if (options.loop_closing.enabled) {
    std::vector<eval::LoopAttempt> attempts;
    for (const auto& l : slam.loop_records()) {
      const geometry::Sim3d& s = l.result.candidate_from_query;
      attempts.push_back({l.query_frame, l.candidate_frame, l.result.closed,
                          geometry::Rigid3d(s.rotation.normalized(), s.translation)});
    }
    r.loops = eval::EvaluateLoops(gt_poses, attempts, options.evaluation.loops);
    MarkReobserved(slam.map(), options.loop_closing.covisible_min_weight, &*r.loops);
  }
  return r;
}

// map_lidar.ply from the estimate and, with reference poses, map_lidar_gt.ply
// and the cloud-to-cloud distance between the two.
struct LidarMapSummary {
  LidarMapStats est, gt;
  std::optional<eval::CloudDistance> c2c;  // estimate (ATE-aligned) to the reference-pose map
  double seconds = 0;
  double mb = 0;  // map_lidar.ply's size
  double peak_rss_before_mb = 0;  // the run's peak before the maps were made
  size_t peak_voxels = 0;         // both maps together
};

std::optional<LidarMapSummary> WriteLidarMaps(const RunOutput& out, const SlamOptions& options,
                                              const io::YutoDataset& dataset, const io::Trajectory& est,
                                              const RunEvaluation& e,
                                              const std::optional<geometry::Rigid3d>& out_from_world,
                                              const cv::Mat& usable) {
  if (!options.lidar_map.enabled || est.size() < 2) return std::nullopt;
  core::Stopwatch sw;
  LidarMapSummary r;
  r.peak_rss_before_mb = PeakRssMb();
  const bool utm = options.output.frame == "utm";
  const std::string voxel = ", voxel " + Num(options.lidar_map.voxel_m) + " m";
  const geometry::Sim3d out_from_est(out_from_world.value_or(geometry::Rigid3d()));
  std::vector<LidarMapSpec> specs(1);
  specs[0].world_from_cam = &est;
  specs[0].ply = out.File("map_lidar.ply");
  specs[0].comment = std::string("hdpv registered LiDAR map from the estimated trajectory, ") +
                     (utm ? "UTM (anchored at the first reference pose)" : "SLAM world frame") + voxel;
  specs[0].out_from_build = out_from_est;
  if (e.ev) {
    // With reference poses both maps are built in the reference's local
    // frame (the estimate through the ATE alignment), so that they share
    // their tiles and can be compared; the reference-pose map is written
    // where the estimate's is: the SLAM world (through the ATE alignment) or
    // UTM.
    const geometry::Sim3d& gt_from_est = e.ev->ate.gt_from_est;
    specs[0].build_from_world = gt_from_est;
    specs[0].out_from_build = out_from_est * gt_from_est.Inverse();
    LidarMapSpec gt;
    gt.world_from_cam = &e.gt;
    gt.colour = false;
    gt.ply = out.File("map_lidar_gt.ply");
    gt.comment = std::string("hdpv registered LiDAR map from the reference poses, ") +
                 (utm ? "UTM" : "SLAM world frame (through the ATE alignment)") + voxel;
    gt.out_from_build = utm ? geometry::Sim3d(1.0, Eigen::Quaterniond::Identity(), dataset.origin_enh())
                            : gt_from_est.Inverse();
    specs.push_back(gt);
  }
  const LidarMapsResult maps = BuildLidarMaps(dataset, specs, options.lidar_map, usable, specs.size() == 2);
  r.est = maps.stats[0];
  if (specs.size() == 2) r.gt = maps.stats[1];
  r.c2c = maps.c2c;
  r.peak_voxels = maps.peak_voxels;
  r.mb = std::filesystem::file_size(out.File("map_lidar.ply")) / 1e6;
  r.seconds = sw.ElapsedMs() / 1000.0;
  HDPV_LOG_INFO(
      "LiDAR map: {} scans, {} returns -> {} points ({} on the vehicle, {} out of range; at most {} voxels held "
      "at once, {} spilled), {:.1f} MB, {:.1f} s{}",
      r.est.scans_used, r.est.returns_used, r.est.points, r.est.returns_vehicle, r.est.returns_range,
      r.peak_voxels, r.est.voxels_spilled + r.gt.voxels_spilled,
      r.mb, r.seconds,
      r.c2c ? fmt::format("; to the reference-pose map: median {:.3f} m, 95 % {:.3f} m", r.c2c->median_m,
                          r.c2c->p95_m)
            : std::string());
  return r;
}

std::string LidarMapJson(const std::optional<LidarMapSummary>& m) {
  if (!m) return "null";
  std::ostringstream j;
  j << "{\"scans\": " << m->est.scans_used << ", \"scans_outside_trajectory\": " << m->est.scans_outside
    << ", \"returns\": " << m->est.returns_used << ", \"returns_on_vehicle\": " << m->est.returns_vehicle
    << ", \"returns_out_of_range\": " << m->est.returns_range << ", \"points\": " << m->est.points
    << ", \"file_mb\": " << Num(m->mb, 4) << ", \"seconds\": " << Num(m->seconds, 4)
    << ", \"peak_voxels\": " << m->peak_voxels
    << ", \"voxels_spilled\": " << m->est.voxels_spilled + m->gt.voxels_spilled
    << ", \"peak_rss_before_mb\": " << Num(m->peak_rss_before_mb, 4);
  if (m->c2c) {
    j << ", \"reference_points\": " << m->gt.points << ", \"c2c_median_m\": " << Num(m->c2c->median_m)
      << ", \"c2c_p95_m\": " << Num(m->c2c->p95_m) << ", \"c2c_mean_m\": " << Num(m->c2c->mean_m)
      << ", \"c2c_plane_median_m\": " << Num(m->c2c->plane_median_m)
      << ", \"c2c_plane_p95_m\": " << Num(m->c2c->plane_p95_m);
  }
  j << "}";
  return j.str();
}

std::string LidarMapCell(const std::optional<LidarMapSummary>& m) {
  if (!m) return "off";
  std::string cell = std::to_string(m->est.points) + " points";
  if (m->c2c) cell += "; " + Num(m->c2c->median_m, 3) + " / " + Num(m->c2c->p95_m, 3);
  return cell;
}

// What one run made, shared by metrics.json and the report.
struct RunFacts {
  const SlamOptions& options;
  const SlamSystem& slam;
  const std::optional<EgoVehicle>& ego;
  std::string ego_source;  // estimated | mask_path | none
  size_t frames_tracked;
  std::vector<std::pair<std::string, double>> stage_ms;  // per frame
  double features_with_depth;                            // mean share per frame
  std::optional<LidarMapSummary> lidar_map;
  const BadInputLog& bad_input;
};

// Only for sequences with moving_gt/ (simulated traffic): what of the moving
// objects reached tracking and the map.
std::string MovingObjectsJson(const SlamSystem& slam) {
  const MovingObjectStats& m = slam.stats().moving;
  if (m.frames == 0) return "";
  std::ostringstream j;
  j << ",\n  \"moving_objects\": {\"frames\": " << m.frames << ", \"features\": " << m.features
    << ", \"features_with_range\": " << m.ranges << ", \"inliers\": " << m.inliers
    << ", \"inlier_share\": " << Num(m.InlierShare())
    << ", \"lidar_returns\": " << m.lidar_returns << ", \"landmarks_created\": " << m.landmarks_created
    << ", \"landmarks_in_map\": " << slam.MovingLandmarksInMap() << "}";
  return j.str();
}

std::string MetricsJson(const RunFacts& f, const RunSummary& summary, const RunEvaluation& e) {
  const SlamOptions& options = f.options;
  const SlamStats& st = f.slam.stats();
  std::ostringstream json;
  json << "{\n";
  if (e.ev) {
    json << "  \"ate_rmse_m\": " << Num(summary.ate_rmse_m)
         << ",\n  \"rte_percent\": " << Num(summary.rte_percent)
         << ",\n  \"rre_deg_per_m\": " << Num(summary.rre_deg_per_m)
         << ",\n  \"n_pairs\": " << e.ev->kitti.n_pairs << ",\n";
  }
  const auto& a = st.association;
  json << "  \"frames\": " << summary.frames << ",\n  \"frames_tracked\": " << f.frames_tracked
       << ",\n  \"frames_lost\": " << st.frames_lost << ",\n  \"frames_skipped\": " << st.frames_skipped
       << ",\n  \"map_segments\": " << st.segments << ",\n  \"map_segments_merged\": " << st.segments_merged
       << ",\n  \"map_segments_rejoined\": " << st.segments_rejoined
       << ",\n  \"relocalisation\": {\"attempts\": " << st.relocalisation_attempts
       << ", \"frames_relocalised\": " << st.frames_relocalised
       << ", \"frames_bootstrapped\": " << st.frames_bootstrapped << "}"
       << ",\n  \"lidar_bridge\": {\"frames_bridged\": " << st.frames_bridged
       << ", \"refused\": " << st.bridges_refused << "}"
       << MovingObjectsJson(f.slam)
       << ",\n  \"keyframes\": " << summary.keyframes
       << ",\n  \"keyframes_culled\": " << st.keyframes_culled
       << ",\n  \"map_points\": " << summary.map_points
       << ",\n  \"landmarks_from_depth\": " << st.landmarks_from_depth
       << ",\n  \"landmarks_triangulated\": " << st.landmarks_triangulated
       << ",\n  \"features_with_depth_fraction\": " << Num(f.features_with_depth)
       << ",\n  \"rejected\": {\"tracking_outliers\": " << st.tracking_rejected
       << ", \"landmarks_culled\": " << st.landmarks_culled
       << ", \"landmarks_below_road\": " << st.landmarks_below_road
       << ", \"lidar_returns_on_mask\": " << st.lidar_on_mask << "}"
       << ",\n  \"road_below_camera_m\": " << Num(f.slam.road_below_camera_m())
       << ",\n  \"ego_mask\": {\"source\": \"" << f.ego_source
       << "\", \"fraction\": " << Num(f.ego ? f.ego->mask.fraction : 0.0)
       << ", \"frames_compared\": " << (f.ego ? f.ego->mask.frames_used : 0) << "}"
       << ",\n  \"local_ba\": {\"runs\": " << st.ba_runs << ", \"mean_window_keyframes\": "
       << Num(st.MeanBAWindowKeyframes())
       << ", \"ranged_features_per_window_keyframe\": "
       << Num(st.RangedPerBAWindowKeyframe())
       << "}"
       << ",\n  \"up_prior\": {\"enabled\": " << (options.mapping.up_prior.enabled ? "true" : "false")
       << ", \"keyframes_measured\": " << st.up_measured << ", \"keyframes_refused\": " << st.up_refused
       << "}"
       << ",\n  \"depth_association\": {\"enabled\": "
       << (options.depth_association.enabled ? "true" : "false")
       << ", \"theta_m\": " << Num(options.depth_association.theta_m)
       << ", \"updated_policy_a\": " << a.updated_policy_a << ", \"updated_policy_b\": " << a.updated_policy_b
       << ", \"beyond_theta\": " << a.beyond_theta << ", \"kept\": " << a.kept
       << ", \"outside_or\": " << a.outside_or << ", \"no_point\": " << a.no_point
       << "},\n  \"densifier\": \"" << options.depth.densifier.method
       << "\",\n  \"loop_closing\": " << (options.loop_closing.enabled ? "true" : "false")
       << ",\n  \"loops_detected\": " << st.loops_detected << ",\n  \"loops_closed\": " << st.loops_closed
       << ",\n  \"loop_s\": " << Num(st.loop_s) << ",\n  \"wall_s\": " << Num(summary.wall_s)
       << ",\n  \"fps\": " << Num(summary.fps) << ",\n  \"peak_rss_mb\": " << Num(PeakRssMb())
       << ",\n  \"stage_ms\": {";
  for (size_t i = 0; i < f.stage_ms.size(); ++i) {
    json << (i ? ", " : "") << "\"" << f.stage_ms[i].first << "\": " << Num(f.stage_ms[i].second, 4);
  }
  json << "},\n  \"lidar_map\": " << LidarMapJson(f.lidar_map)
       << ",\n  \"bad_input\": " << f.bad_input.ToJson()
       << ",\n  \"resumed_at_frame\": " << summary.resumed_at_frame;
  if (e.loops) json << ",\n  \"loop_evaluation\": " << eval::ToJson(*e.loops);
  if (e.ev) json << ",\n  \"evaluation\": " << eval::ToJson(*e.ev);
  json << "\n}\n";
  return json.str();
}

std::string LoopEventsCell(const std::optional<eval::LoopEvalResult>& loops) {
  if (!loops) return "loop closing off";
  auto kind = [&](eval::RevisitKind k) {
    return std::to_string(loops->EventsClosed(k)) + "/" + std::to_string(loops->Events(k));
  };
  return kind(eval::RevisitKind::kSame) + " / " + kind(eval::RevisitKind::kOpposite) + " / " +
         kind(eval::RevisitKind::kCrossing) + ", " + std::to_string(loops->FalseClosures());
}

// The estimate paired with the reference as EvaluateRun paired it (same
// association, so pair k has ate.errors[k]), after the ATE alignment.
std::vector<ReportInput::PathPoint> ReportPath(const SlamOptions& options, const RunEvaluation& e,
                                               const io::Trajectory& est) {
  const auto pairs = io::AssociateByTime(e.gt, est, options.evaluation.association);
  std::vector<ReportInput::PathPoint> path;
  if (pairs.size() != e.ev->ate.errors.size() || pairs.size() != e.ev->path_distance_m.size()) return path;
  for (size_t k = 0; k < pairs.size(); ++k) {
    ReportInput::PathPoint p;
    p.frame = static_cast<int>(pairs[k].first);  // the reference poses are indexed by frame
    p.distance_m = e.ev->path_distance_m[k];
    p.error_m = e.ev->ate.errors[k];
    p.estimate = e.ev->ate.gt_from_est * est[pairs[k].second].world_from_cam.translation;
    path.push_back(p);
  }
  return path;
}

// Per-frame series, loops, keyframes and map points of the run for the report.
void ReportRunRecords(const SlamSystem& slam, const geometry::Sim3d& gt_from_est, ReportInput* rin) {
  rin->stage_names = {"load", "depth", "features", "tracking", "association", "mapping", "loop"};
  for (const FrameRecord& r : slam.records()) {
    ReportInput::Frame f;
    f.frame = static_cast<int>(r.id.value);
    f.state = r.state == FrameState::kTracked       ? 't'
              : r.state == FrameState::kInitialised ? 'i'
              : r.state == FrameState::kLost        ? 'l'
                                                    : 's';
    f.keyframe = r.keyframe;
    f.inliers = r.inliers;
    f.features = r.features;
    f.depth = r.depth;
    f.association_a = r.association_a;
    f.association_b = r.association_b;
    f.association_refused = r.association_refused;
    const StageTimes& t = r.times;
    f.stage_ms = {t.load, t.depth, t.features, t.tracking, t.association, t.mapping, t.loop};
    rin->frames.push_back(std::move(f));
  }
  for (const auto& [id, kf] : slam.map().keyframes())
    rin->keyframe_frames.push_back(static_cast<int>(kf.frame.value));
  std::sort(rin->keyframe_frames.begin(), rin->keyframe_frames.end());
  for (const auto& l : slam.loop_records()) {
    rin->loops.push_back({l.query_frame, l.candidate_frame, l.result.closed, l.result.bow_score,
                          l.result.inliers, l.result.pose_inliers, l.result.structure_inliers,
                          l.result.correction_m, l.result.reason});
  }
  rin->map_points.reserve(slam.map().NumLandmarks());
  for (const auto& [id, lm] : slam.map().landmarks()) {
    const Eigen::Vector3d p = gt_from_est * lm.p_in_world;
    using P = ReportInput::Provenance;
    const P provenance = lm.modified_by_depth                                   ? P::kMovedByDepth
                         : lm.origin == mapping::LandmarkOrigin::kTriangulation ? P::kTriangulated
                                                                                : P::kDepth;
    rin->map_points.push_back({static_cast<float>(p.x()), static_cast<float>(p.y()), provenance});
  }
  rin->snapshots = slam.snapshots();
}

std::string ReportHtml(const RunFacts& f, const RunSummary& summary, const RunEvaluation& e,
                       const io::Trajectory& est, const std::string& config_yaml) {
  const SlamStats& st = f.slam.stats();
  const auto& a = st.association;
  ReportInput rin;
  rin.title = "hdpv_slam — " + f.options.dataset.path;
  for (const auto& p : e.gt) rin.ground_truth.push_back(p.world_from_cam.translation);
  rin.path = ReportPath(f.options, e, est);
  rin.alignment = f.options.evaluation.align;
  rin.evaluation = *e.ev;
  rin.theta_m = f.options.depth_association.enabled ? f.options.depth_association.theta_m : 0.0;
  ReportRunRecords(f.slam, e.ev->ate.gt_from_est, &rin);
  rin.metrics = {
      {"ATE RMSE (m)", Num(summary.ate_rmse_m, 4)},
      {"RTE (%)", Num(summary.rte_percent, 4)},
      {"RRE (deg/m)", Num(summary.rre_deg_per_m, 4)},
      {"scale error (%, median over 50 m windows)", Num(100 * e.ev->scale.median, 3)},
      {"frames / tracked / lost / skipped",
       std::to_string(summary.frames) + " / " + std::to_string(est.size()) + " / " +
           std::to_string(st.frames_lost) + " / " + std::to_string(st.frames_skipped)},
      {"map segments (joined again by tracking / by loops); lost frames relocalised / tried; gaps bridged by "
       "the LiDAR / refused",
       std::to_string(st.segments) + " (" + std::to_string(st.segments_rejoined) + " / " +
           std::to_string(st.segments_merged) + "); " +
           std::to_string(st.frames_relocalised) + " / " + std::to_string(st.relocalisation_attempts) + "; " +
           std::to_string(st.frames_bridged) + " / " + std::to_string(st.bridges_refused)},
      {"keyframes", std::to_string(summary.keyframes)},
      {"local BA window: mean keyframes; their features on ranged landmarks per keyframe",
       Num(st.MeanBAWindowKeyframes(), 3) + "; " + Num(st.RangedPerBAWindowKeyframe(), 3)},
      {"features with depth (mean share per frame)", Num(f.features_with_depth, 3)},
      {"ego vehicle masked (share of the panorama)", f.ego ? Num(f.ego->mask.fraction, 3) : f.ego_source},
      {"map points", std::to_string(summary.map_points)},
      {"landmarks found under the road (moved onto it; cars ahead and repeated road paint); road below the camera (m)",
       std::to_string(st.landmarks_below_road) + "; " +
           (f.slam.road_below_camera_m() > 0 ? Num(f.slam.road_below_camera_m(), 3) : std::string("not measured"))},
      {"depth association updates (a / b)",
       std::to_string(a.updated_policy_a) + " / " + std::to_string(a.updated_policy_b)},
      {"loops detected / closed",
       std::to_string(st.loops_detected) + " / " + std::to_string(st.loops_closed)},
      {"true revisits closed (same / opposite / crossing direction), false closures",
       LoopEventsCell(e.loops)},
      {"registered LiDAR map; distance to the reference-pose map, median / 95 % (m)",
       LidarMapCell(f.lidar_map)},
      {"bad input items (dataset.on_bad_frame; named in metrics.json and run.log)",
       std::to_string(f.bad_input.size())},
      {"wall time (s), fps", Num(summary.wall_s, 4) + ", " + Num(summary.fps, 4)},
      {"peak memory (MB)", Num(PeakRssMb(), 4)}};
  if (const MovingObjectStats& mv = st.moving; mv.frames > 0) {
    rin.metrics.push_back(
        {"on moving cars and pedestrians (moving_gt): features / pose inliers (share of all) / landmarks made / "
         "in the map",
         std::to_string(mv.features) + " / " + std::to_string(mv.inliers) + " (" +
             Num(mv.InlierShare(), 3) + ") / " +
             std::to_string(mv.landmarks_created) + " / " + std::to_string(f.slam.MovingLandmarksInMap())});
  }
  rin.stage_ms = f.stage_ms;
  rin.config_yaml = config_yaml;
  if (f.ego) {
    rin.ego_mask_jpeg_base64 = JpegBase64(f.ego->overlay);
    std::ostringstream cap;
    cap << std::fixed << std::setprecision(1) << "Found from " << f.ego->mask.frames_used
        << " frames spread over the sequence: " << 100 * f.ego->mask.fraction
        << " % of the panorama (red) gets no features. Written as ego_mask.png.";
    rin.ego_mask_caption = cap.str();
  }
  return RenderReportHtml(rin);
}

}  // namespace

RunSummary RunSlam(RunRequest request) {
  const SlamOptions& options = request.options;
  core::Stopwatch wall;
  // Everything that can fail on bad input happens before any frame is processed.
  const io::YutoDataset dataset = io::YutoDataset::Open(options.dataset);
  if (options.output.frame == "utm" && dataset.rows().empty())
    throw InputError("output.frame: utm needs the reference poses, and " +
                     dataset.ground_truth_path().string() + " has none");
  if (options.depth.ground_truth_depth && !dataset.has_depth_gt())
    throw InputError("depth.ground_truth_depth: " + dataset.depth_gt_dir().string() +
                     " does not exist (only simulated sequences have depth ground truth)");
  HDPV_CHECK(request.checkpoint_every >= 0, "checkpoint_every must be >= 0");
  // OpenCV's pool (every stage's parallel loops): -1 restores its default of every core.
  cv::setNumThreads(options.threads == 0 ? -1 : options.threads);
  const std::filesystem::path checkpoint_file = CheckpointFile(request.output_dir);
  std::optional<Checkpoint> resume = std::move(request.resume);
  const std::string fingerprint = DatasetFingerprint(dataset);
  if (resume) {
    CheckResumable(*resume, options, dataset, fingerprint);
  } else if (std::filesystem::exists(checkpoint_file)) {
    if (!request.overwrite)
      throw InputError(checkpoint_file.string() +
                       " holds an interrupted run for this output: continue it with "
                       "--resume " +
                       request.output_dir.string() + ", or start over with --overwrite");
    std::filesystem::remove_all(CheckpointDir(request.output_dir));
  }
  RunOutput out(request.output_dir, request.overwrite);
  core::LoggingOptions log;
  log.level = options.log_level;
  log.console_level = options.console_log_level;
  log.file = out.File("run.log").string();
  if (resume) {
    // run.log goes on from where the checkpoint left it.
    core::WriteFileAtomically(log.file, [&](std::ostream& o) { o << resume->header.run_log; });
    log.file_append = true;
  }
  core::SetupLogging(log);
  const std::string config_yaml = core::WriteOptions(options);
  core::WriteFileAtomically(out.File("config_effective.yaml"), [&](std::ostream& o) { o << config_yaml; });
  if (resume) {
    HDPV_LOG_INFO("resuming from {} at frame {} of {}", resume->file.string(), resume->header.next_frame,
                  dataset.size());
  } else {
    HDPV_LOG_INFO("dataset {}: {} frames {}x{}, calibration {} / {}", options.dataset.path, dataset.size(),
                  dataset.image_width(), dataset.image_height(), dataset.calibration().lcp_path.string(),
                  dataset.calibration().ccp_path.string());
  }

  SlamSystem slam(options, dataset.cam_from_lidar());
  BadInputLog bad(options.dataset.on_bad_frame == "skip");
  if (resume) {
    bad.Restore(resume->header.bad_input);
  } else {
    bad.AddAll(dataset.skipped_at_open());
  }
  // Recomputed on resume: it depends on the recording only, so it comes out
  // the same (and ego_mask.png is written again).
  const std::optional<EgoVehicle> ego = MaskEgoVehicle(options, out, &slam);
  CheckpointPlan plan;
  plan.file = checkpoint_file;
  plan.every = request.checkpoint_every > 0 ? request.checkpoint_every : (resume ? resume->header.every : 0);
  plan.config_yaml = resume ? resume->header.config_yaml : core::WriteOptions(Absolute(options));
  plan.dataset = fingerprint;
  plan.run_log = log.file;
  const size_t start = resume ? resume->header.next_frame : 0;
  if (resume) {
    RestoreCheckpoint(&*resume, &slam);
    resume.reset();  // its bytes are in the system now
  }
  const size_t frames_before = slam.stats().frames;
  TrackSequence(dataset, options.output.progress, options.threads != 1, wall, start, plan, &slam, &bad);
  bad.LogSummary();

  const SlamStats& st = slam.stats();
  const io::Trajectory est = ToTrajectory(slam.Trajectory());
  const std::optional<geometry::Rigid3d> out_from_world = OutputFromWorld(options, dataset, est);
  WriteTrajectoryFiles(out, options, slam, est, out_from_world);

  RunSummary summary;
  summary.frames = dataset.size();
  summary.frames_lost = st.frames_lost;
  summary.frames_skipped = st.frames_skipped;
  summary.keyframes = slam.map().NumKeyframes();
  summary.map_points = slam.map().NumLandmarks();
  summary.wall_s = wall.ElapsedMs() / 1000.0;
  summary.resumed_at_frame = start;
  summary.fps = (st.frames - frames_before) / std::max(1e-9, summary.wall_s);
  const RunEvaluation evaluation = EvaluateRun(options, dataset, slam, est);
  if (evaluation.ev) {
    summary.has_metrics = true;
    summary.ate_rmse_m = evaluation.ev->ate.stats.rmse;
    summary.rte_percent = evaluation.ev->kitti.rte_percent;
    summary.rre_deg_per_m = evaluation.ev->kitti.rre_deg_per_m;
  }

  const double n = std::max<size_t>(1, st.frames);
  slam.ReleaseTrackingState();
  const RunFacts facts{options,
                       slam,
                       ego,
                       ego ? "estimated" : (options.features.mask_path.empty() ? "none" : "mask_path"),
                       est.size(),
                       {{"load", st.total_ms.load / n},
                        {"depth", st.total_ms.depth / n},
                        {"features", st.total_ms.features / n},
                        {"tracking", st.total_ms.tracking / n},
                        {"association", st.total_ms.association / n},
                        {"mapping", st.total_ms.mapping / n},
                        {"loop", st.total_ms.loop / n}},
                       st.sum_or_fraction / n,
                       WriteLidarMaps(out, options, dataset, est, evaluation, out_from_world,
                                      ego ? EgoUsable(*ego) : cv::Mat()),
                       bad};
  const std::string json = MetricsJson(facts, summary, evaluation);
  core::WriteFileAtomically(out.File("metrics.json"), [&](std::ostream& o) { o << json; });
  if (evaluation.ev && options.output.write_report) {
    const std::string html = ReportHtml(facts, summary, evaluation, est, config_yaml);
    core::WriteFileAtomically(out.File("report.html"), [&](std::ostream& o) { o << html; });
  }
  HDPV_LOG_INFO(
      "keyframe mapping totals (ms): update {:.0f}, depth points {:.0f}, triangulation {:.0f}, "
      "local BA {:.0f}, culling {:.0f}, up direction {:.0f} ({} keyframes measured, {} refused)",
      st.mapping_ms.update, st.mapping_ms.depth_points, st.mapping_ms.triangulation, st.mapping_ms.local_ba,
      st.mapping_ms.culling, st.mapping_ms.up, st.up_measured, st.up_refused);
  HDPV_LOG_INFO("done: {} frames, {} lost, {} keyframes, {} map points, {:.1f} s ({:.1f} fps)",
                summary.frames, st.frames_lost, summary.keyframes, summary.map_points, summary.wall_s,
                summary.fps);
  core::FlushLogging();
  core::SetupLogging(core::LoggingOptions{options.log_level, "", true,
                                          options.console_log_level});  // release run.log before the rename
  out.Commit();
  // The run is complete: its checkpoints are of no further use.
  std::error_code ignored;
  std::filesystem::remove_all(CheckpointDir(request.output_dir), ignored);
  return summary;
}

}  // namespace hdpv::pipeline
