// End-to-end regression on a generated sequence. The sequence is made once per
// build folder (build/e2e/seq) and reused; the SLAM runs are redone each time.
#include <gtest/gtest.h>

#include <cmath>
#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <cstring>

#include "hdpv/eval/cloud_distance.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cstdlib>
#include <vector>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <fstream>
#include <iterator>
#include <regex>
#include <sstream>
#include <string>

namespace fs = std::filesystem;

namespace {

// x y z of a binary PLY written by hdpv (double x y z, uchar r g b).
std::vector<Eigen::Vector3d> ReadPlyPositions(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  size_t n = 0;
  while (std::getline(in, line) && line != "end_header")
    if (line.rfind("element vertex ", 0) == 0) n = std::stoul(line.substr(15));
  std::vector<Eigen::Vector3d> p(n);
  for (size_t i = 0; i < n; ++i) {
    char record[27];
    in.read(record, sizeof(record));
    std::memcpy(p[i].data(), record, 24);
  }
  EXPECT_TRUE(in) << path;
  return p;
}

const fs::path kWork = HDPV_E2E_WORK_DIR;
const fs::path kBin = HDPV_BIN_DIR;
const fs::path kSrc = HDPV_SOURCE_DIR;
// The CI sequence: thresholds.yaml was set on exactly this.
// PanoDARS run: its 61 frames measured ATE 0.099 m with the real rig (ego
// vehicle, one-sided LiDAR; 2026-12-18; 0.035 m on the clean rig before);
// 1.5x that leaves room for platform differences, not for a broken
// densifier (interp's whole-run threshold: tests/regression/thresholds.yaml).
constexpr double PANODARS_ATE_BOUND = 0.15;
const char* kSimArgs = "--preset sample --seed 3 --length 130 --width 1024 --height 512 --quiet";

int RunCmd(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string Read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

double JsonNumber(const std::string& json, const std::string& key) {
  const std::regex re("\"" + key + "\": (-?[0-9.eE+-]+)");
  std::smatch m;
  if (!std::regex_search(json, m, re)) return std::nan("");
  return std::stod(m[1]);
}

const fs::path& Sequence() {
  static const fs::path seq = [] {
    const fs::path s = kWork / "seq";
    if (!fs::exists(s / ".complete")) {
      fs::create_directories(kWork);
      const std::string cmd = (kBin / "hdpv_sim").string() + " " + kSimArgs + " --overwrite --out " + s.string();
      if (RunCmd(cmd) != 0) return fs::path();
      std::ofstream(s / ".complete") << kSimArgs << "\n";
    }
    return s;
  }();
  return seq;
}

// The CI sequence's panoramas, in frame order.
std::vector<fs::path> SortedImages() {
  std::vector<fs::path> images;
  for (const auto& e : fs::directory_iterator(Sequence() / "PanoramicImages")) images.push_back(e.path());
  std::sort(images.begin(), images.end());
  return images;
}

// A copy of the CI sequence under kWork / name: the big folders linked, the
// rest copied (the calibration search does not follow links), and each
// panorama i made by image(i, source, destination).
fs::path LinkedCopy(const std::string& name,
                    const std::function<void(size_t, const fs::path&, const fs::path&)>& image) {
  const fs::path seq = kWork / name;
  fs::remove_all(seq);
  fs::create_directories(seq / "PanoramicImages");
  for (const auto& e : fs::directory_iterator(Sequence())) {
    const auto n = e.path().filename();
    if (n == "PanoramicImages") continue;
    if (n == "LidarData" || n == "depth_gt") fs::create_directory_symlink(e.path(), seq / n);
    else fs::copy(e.path(), seq / n, fs::copy_options::recursive);
  }
  const std::vector<fs::path> images = SortedImages();
  for (size_t i = 0; i < images.size(); ++i) image(i, images[i], seq / "PanoramicImages" / images[i].filename());
  return seq;
}

std::string Slam(const fs::path& out, const std::string& extra = "", const fs::path& dataset = Sequence()) {
  return (kBin / "hdpv_slam").string() + " --config " + (kSrc / "config/sample.yaml").string() + " --dataset " +
         dataset.string() + " --output " + out.string() + " --overwrite --quiet " + extra;
}

TEST(SlamE2E, AccuracyWithinRegressionThresholds) {
  ASSERT_FALSE(Sequence().empty()) << "hdpv_sim failed";
  const fs::path out = kWork / "run_default";
  // As a user runs it: progress on, the console captured.
  std::string cmd = Slam(out);
  cmd.replace(cmd.find(" --quiet "), 9, " ");
  const fs::path console = kWork / "run_default_console.txt";
  ASSERT_EQ(RunCmd(cmd + " >" + console.string() + " 2>&1"), 0);
  // Quiet console: progress by tenths, warnings, the summary (<= 30 lines a
  // km is the target; this is 130 m). Per-loop lines go to run.log only.
  const std::string text = Read(console);
  EXPECT_LE(std::count(text.begin(), text.end(), '\n'), 20) << text;
  EXPECT_EQ(text.find("loop rejected"), std::string::npos) << text;
  EXPECT_NE(text.find("ETA"), std::string::npos) << text;
  EXPECT_NE(Read(out / "run.log").find("loop rejected"), std::string::npos);
  for (const char* f : {"trajectory_tum.txt", "keyframes_tum.txt", "map.ply", "config_effective.yaml", "run.log",
                        "metrics.json", "report.html", "lost_frames.txt", "trajectory_kitti.txt",
                        "trajectory_kitti_times.txt", "map_lidar.ply", "map_lidar_gt.ply"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  const std::string m = Read(out / "metrics.json");
  const YAML::Node t = YAML::LoadFile((kSrc / "tests/regression/thresholds.yaml").string());
  const double ate = JsonNumber(m, "ate_rmse_m"), rte = JsonNumber(m, "rte_percent"),
               rre = JsonNumber(m, "rre_deg_per_m"), lost = JsonNumber(m, "frames_lost");
  std::printf("e2e: ATE %.4f m  RTE %.4f %%  RRE %.5f deg/m  lost %.0f  fps %.2f\n", ate, rte, rre, lost,
              JsonNumber(m, "fps"));
  EXPECT_LE(ate, t["ate_rmse_m"].as<double>()) << "ATE regressed";
  EXPECT_LE(rte, t["rte_percent"].as<double>()) << "RTE regressed";
  EXPECT_LE(rre, t["rre_deg_per_m"].as<double>()) << "RRE regressed";
  EXPECT_LE(lost, t["max_frames_lost"].as<double>()) << "frames lost";
  EXPECT_LE(std::fabs(JsonNumber(m, "scale_error_percent")), t["max_abs_scale_error_percent"].as<double>())
      << "scale error regressed";
  // The ego vehicle was found (the sample has it in view) and written out.
  EXPECT_TRUE(fs::exists(out / "ego_mask.png"));
  EXPECT_GE(JsonNumber(m, "fraction"), t["ego_mask_fraction_min"].as<double>());
  EXPECT_LE(JsonNumber(m, "fraction"), t["ego_mask_fraction_max"].as<double>());
  EXPECT_NE(Read(out / "report.html").find("Ego-vehicle mask"), std::string::npos);
  // The registered LiDAR map lies on the reference-pose map.
  EXPECT_LE(JsonNumber(m, "c2c_plane_median_m"), t["lidar_map_c2c_plane_median_m"].as<double>());
  EXPECT_LE(JsonNumber(m, "c2c_plane_p95_m"), t["lidar_map_c2c_plane_p95_m"].as<double>());
  EXPECT_GT(JsonNumber(m, "points"), 1000);
  {
    // The maps are written tile by tile and measured tile by tile: the
    // figures are those of the whole files measured at once.
    const std::vector<Eigen::Vector3d> est = ReadPlyPositions(out / "map_lidar.ply"),
                                       ref = ReadPlyPositions(out / "map_lidar_gt.ply");
    EXPECT_EQ(static_cast<double>(est.size()), JsonNumber(m, "points"));
    EXPECT_EQ(static_cast<double>(ref.size()), JsonNumber(m, "reference_points"));
    const hdpv::eval::CloudDistance whole = hdpv::eval::CloudToCloud(est, ref);
    EXPECT_NEAR(JsonNumber(m, "c2c_median_m"), whole.median_m, 1e-5 * whole.median_m + 1e-7);
    EXPECT_NEAR(JsonNumber(m, "c2c_p95_m"), whole.p95_m, 1e-5 * whole.p95_m + 1e-7);
    EXPECT_NEAR(JsonNumber(m, "c2c_plane_median_m"), whole.plane_median_m, 1e-5 * whole.plane_median_m + 1e-7);
    EXPECT_NEAR(JsonNumber(m, "c2c_mean_m"), whole.mean_m, 1e-5 * whole.mean_m + 1e-7);
  }
  // KITTI: one 12-value line per tracked frame, as many times.
  const std::string kitti = Read(out / "trajectory_kitti.txt");
  EXPECT_EQ(std::count(kitti.begin(), kitti.end(), '\n'), JsonNumber(m, "frames_tracked"));
  // The trajectory has one pose per tracked frame, every frame tracked.
  EXPECT_EQ(JsonNumber(m, "frames_tracked"), JsonNumber(m, "frames") - lost);
  // The up prior had a measurement on most keyframes (a street has many vertical edges).
  EXPECT_GE(JsonNumber(m, "keyframes_measured"), 0.9 * JsonNumber(m, "keyframes"));
}

// A 20 m route (the CI sequence's first 25 frames): shorter than any KITTI
// length, so no RTE / RRE, which the console and metrics.json say; every
// frame is still posed with metric scale (a collapse gives ATE of metres).
TEST(SlamE2E, ShortRouteIsTrackedAndHasNoRte) {
  ASSERT_FALSE(Sequence().empty());
  const fs::path out = kWork / "run_short";
  const fs::path console = kWork / "run_short_console.txt";
  ASSERT_EQ(RunCmd(Slam(out, "--set dataset.last_frame=24 --set lidar_map.enabled=false") + " >" +
                   console.string() + " 2>&1"),
            0);
  const std::string text = Read(console);
  EXPECT_NE(text.find("RTE n/a"), std::string::npos) << text;
  EXPECT_EQ(text.find("nan"), std::string::npos) << text;
  const std::string m = Read(out / "metrics.json");
  EXPECT_NE(m.find("\"rte_percent\": null"), std::string::npos);
  EXPECT_EQ(JsonNumber(m, "frames"), 25);
  EXPECT_EQ(JsonNumber(m, "frames_tracked"), 25);
  EXPECT_LT(JsonNumber(m, "ate_rmse_m"), 0.3);
}

// output.frame=utm: the first tracked frame sits at its reference pose in
// UTM (East/North/Height of the ground-truth file), the rest follows.
TEST(SlamE2E, UtmOutputAnchoredAtTheFirstReferencePose) {
  ASSERT_FALSE(Sequence().empty());
  const fs::path out = kWork / "run_utm";
  ASSERT_EQ(RunCmd(Slam(out, "--set dataset.last_frame=20 --set output.frame=utm --set lidar_map.voxel_m=0.5")), 0);
  fs::path gt_file;
  for (const auto& e : fs::directory_iterator(Sequence()))
    if (e.path().filename().string().rfind("GroundTruth", 0) == 0) gt_file = e.path();
  ASSERT_FALSE(gt_file.empty());
  std::istringstream gt(Read(gt_file));
  std::string line;
  std::getline(gt, line);  // header
  std::getline(gt, line);
  std::istringstream row(line);
  std::vector<std::string> col((std::istream_iterator<std::string>(row)), std::istream_iterator<std::string>());
  ASSERT_GE(col.size(), 11u) << line;
  const double east = std::stod(col[8]), north = std::stod(col[9]), height = std::stod(col[10]);
  std::istringstream traj(Read(out / "trajectory_tum.txt"));
  std::getline(traj, line);  // comment
  std::getline(traj, line);
  double t = 0, x = 0, y = 0, z = 0;
  std::istringstream(line) >> t >> x >> y >> z;
  EXPECT_NEAR(x, east, 1e-3) << line;
  EXPECT_NEAR(y, north, 1e-3) << line;
  EXPECT_NEAR(z, height, 1e-3) << line;
  EXPECT_NE(Read(out / "map.ply").find("property double x"), std::string::npos);
  EXPECT_NE(Read(out / "map_lidar.ply").find("UTM"), std::string::npos);
}

// Same config + seed: the same trajectory bytes for any thread count (1: all
// on one thread, no prefetch; 4: more threads than cores, prefetch on) and
// under a busy neighbour (two spinning processes for the run's length).
TEST(SlamE2E, SameConfigAndSeedGiveTheSameTrajectory) {
  ASSERT_FALSE(Sequence().empty());
  const fs::path a = kWork / "run_det_a", b = kWork / "run_det_b", c = kWork / "run_det_c";
  ASSERT_EQ(RunCmd(Slam(a, "--set dataset.last_frame=60 --threads 1")), 0);
  const std::string busy = "(yes >/dev/null & y1=$!; yes >/dev/null & y2=$!; " +
                           Slam(b, "--set dataset.last_frame=60 --threads 4") + "; rc=$?; kill $y1 $y2; exit $rc)";
  ASSERT_EQ(RunCmd(busy), 0);
  ASSERT_EQ(RunCmd(Slam(c, "--set dataset.last_frame=60")), 0);
  const std::string ta = Read(a / "trajectory_tum.txt");
  EXPECT_GT(ta.size(), 1000u);
  EXPECT_EQ(ta, Read(b / "trajectory_tum.txt"));
  EXPECT_EQ(ta, Read(c / "trajectory_tum.txt"));
  EXPECT_EQ(Read(a / "map.ply"), Read(b / "map.ply"));
}

// PanoDARS end to end (network, PSO over both cores, Delaunay correction) on
// the first 60 frames: every frame tracked, metric accuracy, and the
// trajectory repeats exactly (the PSO sweeps run in parallel).
TEST(SlamE2E, PanoDarsRunsEndToEndDeterministically) {
  ASSERT_FALSE(Sequence().empty());
  const fs::path a = kWork / "run_panodars_a", b = kWork / "run_panodars_b";
  const std::string extra = "--set depth.densifier.method=panodars --set dataset.last_frame=60";
  ASSERT_EQ(RunCmd(Slam(a, extra)), 0);
  ASSERT_EQ(RunCmd(Slam(b, extra)), 0);
  const std::string m = Read(a / "metrics.json");
  EXPECT_NE(m.find("\"densifier\": \"panodars\""), std::string::npos) << m.substr(0, 400);
  EXPECT_EQ(JsonNumber(m, "frames_lost"), 0);
  const double ate = JsonNumber(m, "ate_rmse_m");
  std::printf("e2e PanoDARS (61 frames): ATE %.4f m  fps %.2f\n", ate, JsonNumber(m, "fps"));
  EXPECT_LT(ate, PANODARS_ATE_BOUND);
  EXPECT_EQ(Read(a / "trajectory_tum.txt"), Read(b / "trajectory_tum.txt"));
}

TEST(SlamE2E, BadInputFailsBeforeWorkAndLeavesNoOutput) {
  ASSERT_FALSE(Sequence().empty());
  const fs::path out = kWork / "run_bad";
  fs::remove_all(out);
  // A dataset folder that does not exist.
  EXPECT_EQ(RunCmd(Slam(out, "", kWork / "nope") + " 2>/dev/null"), 2);
  EXPECT_FALSE(fs::exists(out));
  // An unknown config key, named in the message.
  const fs::path log = kWork / "bad_key.txt";
  EXPECT_EQ(RunCmd(Slam(out, "--set tracking.serch_radius_px=3") + " 2>" + log.string()), 2);
  EXPECT_NE(Read(log).find("tracking.serch_radius_px"), std::string::npos) << Read(log);
  EXPECT_FALSE(fs::exists(out));
  // An existing non-empty output folder without --overwrite.
  fs::create_directories(out);
  std::ofstream(out / "keep.txt") << "x";
  const std::string no_overwrite = std::regex_replace(Slam(out), std::regex(" --overwrite"), "");
  EXPECT_EQ(RunCmd(no_overwrite + " 2>/dev/null"), 2);
  EXPECT_TRUE(fs::exists(out / "keep.txt"));
  for (const auto& e : fs::directory_iterator(kWork)) {
    EXPECT_EQ(e.path().string().find(".partial-"), std::string::npos) << "staging left: " << e.path();
  }
}

TEST(SlamE2E, UndecodableFrameIsSkippedAndCounted) {
  ASSERT_FALSE(Sequence().empty());
  // A copy of the sequence (links, except one image replaced by garbage).
  const std::vector<fs::path> images = SortedImages();
  const fs::path seq = LinkedCopy("seq_corrupt", [](size_t i, const fs::path& src, const fs::path& dst) {
    if (i == 10) std::ofstream(dst) << "not a jpeg";
    else fs::create_symlink(src, dst);
  });
  const fs::path out = kWork / "run_corrupt";
  ASSERT_EQ(RunCmd(Slam(out, "--set dataset.last_frame=30", seq)), 0);
  const std::string m = Read(out / "metrics.json");
  EXPECT_EQ(JsonNumber(m, "frames_skipped"), 1);
  EXPECT_EQ(JsonNumber(m, "frames_tracked"), 30);
  EXPECT_NE(Read(out / "lost_frames.txt").find("skipped"), std::string::npos);
  EXPECT_NE(Read(out / "run.log").find(images[10].filename().string()), std::string::npos);
}

// A camera dropout: panoramas 100..102 of the CI sequence (a straight
// stretch) are black, nothing to match in them. They are lost; the next
// frame starts a new map segment at the motion model's guess and the one
// after it is tracked in the old map again (tracking.relocalisation.
// rejoin_frames), which moves the new segment onto it: one map. Without the
// rejoin the segments stay apart (no loop follows on this route).
TEST(SlamE2E, CameraDropoutRejoinsTheMap) {
  ASSERT_FALSE(Sequence().empty());
  const cv::Mat first = cv::imread(SortedImages().front().string());
  ASSERT_FALSE(first.empty());
  const cv::Mat black(first.size(), first.type(), cv::Scalar::all(0));
  const fs::path seq = LinkedCopy("seq_dropout", [&](size_t i, const fs::path& src, const fs::path& dst) {
    if (i < 100 || i > 102) fs::create_symlink(src, dst);
    else if (!cv::imwrite(dst.string(), black)) throw std::runtime_error("cannot write " + dst.string());
  });
  const YAML::Node t = YAML::LoadFile((kSrc / "tests/regression/thresholds.yaml").string());
  const fs::path out = kWork / "run_dropout";
  ASSERT_EQ(RunCmd(Slam(out, "", seq)), 0);
  const std::string m = Read(out / "metrics.json");
  EXPECT_EQ(JsonNumber(m, "frames_lost"), 3);
  EXPECT_EQ(JsonNumber(m, "map_segments"), 2);
  EXPECT_EQ(JsonNumber(m, "map_segments_rejoined"), 1);
  // Relocalisation is tried on the first black frame; on the others no map
  // could start either (no feature), so there is nothing to track against.
  // The rejoining frame may need one more: when tracking it in the old map
  // from the motion model's guess across the dropout fails, relocalising it
  // there is what rejoins (with mapping.local_ba.max_window_keyframes 12).
  EXPECT_GE(JsonNumber(m, "attempts"), 1);
  EXPECT_LE(JsonNumber(m, "attempts"), 2);
  EXPECT_LE(JsonNumber(m, "ate_rmse_m"), t["ate_rmse_m"].as<double>());
  EXPECT_NE(Read(out / "run.log").find("tracked again in the map left at keyframe"), std::string::npos);

  const fs::path apart = kWork / "run_dropout_apart";
  ASSERT_EQ(RunCmd(Slam(apart, "--set tracking.relocalisation.rejoin_frames=0", seq)), 0);
  const std::string m0 = Read(apart / "metrics.json");
  EXPECT_EQ(JsonNumber(m0, "map_segments"), 2);
  EXPECT_EQ(JsonNumber(m0, "map_segments_rejoined"), 0);
}

// A recording gap in a turn (panoramas 66-75 missing, 8.6 m and 45 deg; the
// LiDAR scans still there): the scans across it give the next frame's pose
// (tracking.lidar_bridge), from which it is tracked in the map again: one
// map segment, no frame lost. From the motion model's guess (3.8 m off) the
// run broke in two and no loop follows on this route (ATE 7.6 m).
TEST(SlamE2E, RecordingGapInATurnIsBridgedByTheLidar) {
  ASSERT_FALSE(Sequence().empty());
  const fs::path seq = LinkedCopy("seq_gap", [&](size_t i, const fs::path& src, const fs::path& dst) {
    if (i < 66 || i > 75) fs::create_symlink(src, dst);
  });
  const YAML::Node t = YAML::LoadFile((kSrc / "tests/regression/thresholds.yaml").string());
  const fs::path out = kWork / "run_gap";
  ASSERT_EQ(RunCmd(Slam(out, "", seq)), 0);
  const std::string m = Read(out / "metrics.json");
  EXPECT_EQ(JsonNumber(m, "frames_skipped"), 10);
  EXPECT_EQ(JsonNumber(m, "frames_lost"), 0);
  EXPECT_EQ(JsonNumber(m, "map_segments"), 1);
  EXPECT_EQ(JsonNumber(m, "frames_bridged"), 1);
  EXPECT_LE(JsonNumber(m, "ate_rmse_m"), t["ate_rmse_m"].as<double>());  // 0.207 m measured
  EXPECT_NE(Read(out / "run.log").find("frame 76: 10 frames without a pose before it, bridged by LiDAR odometry"),
            std::string::npos);
  EXPECT_NE(Read(out / "report.html").find("gaps bridged by the LiDAR / refused</th><td>1 (0 / 0); 0 / 0; 1 / 0<"),
            std::string::npos);
}

// moving_gt/ (the simulator's moving-object masks) is read for evaluation
// only: with a mask over every whole panorama the trajectory is the one
// without masks, byte for byte, and each count equals the run's own total
// (every feature, inlier and landmark is "on a moving object").
TEST(SlamE2E, MovingObjectMasksAreCountedAndChangeNothing) {
  ASSERT_FALSE(Sequence().empty());
  // The first test's run, when it was made by this build (else a run of its own).
  fs::path ref = kWork / "run_default";
  if (!fs::exists(ref / "trajectory_tum.txt") ||
      fs::last_write_time(ref / "trajectory_tum.txt") < fs::last_write_time(kBin / "hdpv_slam")) {
    ref = kWork / "run_moving_reference";
    ASSERT_EQ(RunCmd(Slam(ref)), 0);
  }
  const cv::Mat first = cv::imread(SortedImages().front().string());
  ASSERT_FALSE(first.empty());
  const cv::Mat all(first.size(), CV_8U, cv::Scalar(255));
  const fs::path seq = LinkedCopy("seq_moving", [](size_t, const fs::path& src, const fs::path& dst) {
    fs::create_symlink(src, dst);
  });
  fs::create_directories(seq / "moving_gt");
  for (const fs::path& img : SortedImages()) {
    const fs::path mask = seq / "moving_gt" / img.filename().replace_extension(".png");
    ASSERT_TRUE(cv::imwrite(mask.string(), all)) << mask;
  }
  const fs::path out = kWork / "run_moving";
  ASSERT_EQ(RunCmd(Slam(out, "", seq)), 0);
  EXPECT_EQ(Read(out / "trajectory_tum.txt"), Read(ref / "trajectory_tum.txt"));
  const std::string m = Read(out / "metrics.json");
  const size_t at = m.find("\"moving_objects\"");
  ASSERT_NE(at, std::string::npos) << m;
  const std::string mv = m.substr(at, m.find('}', at) - at);
  EXPECT_EQ(JsonNumber(mv, "frames"), JsonNumber(m, "frames_tracked") - 1);  // the map's first frame is not tracked
  EXPECT_EQ(JsonNumber(mv, "inlier_share"), 1.0);
  EXPECT_GT(JsonNumber(mv, "inliers"), 1000);
  EXPECT_GE(JsonNumber(mv, "features"), JsonNumber(mv, "inliers"));
  EXPECT_GT(JsonNumber(mv, "features_with_range"), 0);
  EXPECT_GT(JsonNumber(mv, "lidar_returns"), 0);
  EXPECT_EQ(JsonNumber(mv, "landmarks_created"),
            JsonNumber(m, "landmarks_from_depth") + JsonNumber(m, "landmarks_triangulated"));
  EXPECT_EQ(JsonNumber(mv, "landmarks_in_map"), JsonNumber(m, "map_points"));
  // Without masks there is no such entry.
  EXPECT_EQ(Read(ref / "metrics.json").find("moving_objects"), std::string::npos);
}

// A copy of the CI sequence made of links, with the defects `kinds` holds:
// "truncated" (scan 5 cut to 1001 bytes), "nan" (frame 2's scan all NaN),
// "noscan" (frame 3's scans removed), "duplicate" (frame 5's row twice),
// "badrow" (a word in frame 7's East column).
fs::path BrokenCopy(const std::string& name, const std::vector<std::string>& kinds) {
  auto has = [&](const char* k) { return std::find(kinds.begin(), kinds.end(), k) != kinds.end(); };
  const fs::path seq = kWork / name;
  fs::remove_all(seq);
  fs::create_directories(seq / "LidarData");
  fs::path gt_name;
  for (const auto& e : fs::directory_iterator(Sequence())) {
    const auto n = e.path().filename();
    if (n == "LidarData") continue;
    if (n.string().rfind("GroundTruth", 0) == 0) gt_name = n;
    if (n == "PanoramicImages" || n == "depth_gt") fs::create_directory_symlink(e.path(), seq / n);
    else fs::copy(e.path(), seq / n, fs::copy_options::recursive);
  }
  std::vector<std::string> lines;
  {
    std::istringstream in(Read(seq / gt_name));
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  auto time_of = [&](size_t frame) {  // lines[0] is the header
    std::istringstream row(lines[frame + 1]);
    std::string tok;
    for (int c = 0; c < 6; ++c) row >> tok;
    return std::stod(tok);
  };
  const double t3 = time_of(3), t2 = time_of(2);
  std::vector<fs::path> scans;
  for (const auto& e : fs::directory_iterator(Sequence() / "LidarData")) scans.push_back(e.path());
  std::sort(scans.begin(), scans.end());
  // The NaN scan is the one frame 2 is paired with (the nearest), so the run reads it.
  size_t nearest2 = 0;
  for (size_t i = 0; i < scans.size(); ++i) {
    if (std::abs(std::stod(scans[i].stem().string()) * 1e-9 - t2) <
        std::abs(std::stod(scans[nearest2].stem().string()) * 1e-9 - t2))
      nearest2 = i;
  }
  for (size_t i = 0; i < scans.size(); ++i) {
    const fs::path dst = seq / "LidarData" / scans[i].filename();
    const double t = std::stod(scans[i].stem().string()) * 1e-9;
    if (has("noscan") && std::abs(t - t3) < 0.25) continue;
    if (has("truncated") && i == 5) {
      std::ofstream(dst, std::ios::binary) << std::string(1001, '\1');
    } else if (has("nan") && i == nearest2) {
      const float nan = std::nanf("");
      std::ofstream o(dst, std::ios::binary);
      for (uintmax_t k = 0; k < fs::file_size(scans[i]) / 4; ++k) o.write(reinterpret_cast<const char*>(&nan), 4);
    } else {
      fs::create_symlink(scans[i], dst);
    }
  }
  if (has("badrow")) {
    std::istringstream row(lines[8]);
    std::vector<std::string> tok((std::istream_iterator<std::string>(row)), std::istream_iterator<std::string>());
    tok[8] = "east";
    lines[8].clear();
    for (const auto& t : tok) lines[8] += (lines[8].empty() ? "" : " ") + t;
  }
  if (has("duplicate")) lines.insert(lines.begin() + 7, lines[6]);
  std::ofstream o(seq / gt_name);
  for (const auto& l : lines) o << l << "\n";
  return seq;
}

// dataset.on_bad_frame: skip leaves each broken item out, names it in
// run.log and metrics.json, and the run completes.
TEST(SlamE2E, BrokenInputIsLeftOutAndNamedUnderSkip) {
  ASSERT_FALSE(Sequence().empty());
  const fs::path seq = BrokenCopy("seq_broken", {"truncated", "nan", "noscan", "duplicate", "badrow"});
  const fs::path out = kWork / "run_broken";
  ASSERT_EQ(RunCmd(Slam(out, "--set dataset.last_frame=30", seq)), 0);
  const std::string m = Read(out / "metrics.json"), log = Read(out / "run.log");
  EXPECT_EQ(JsonNumber(m, "count"), 5) << m;
  for (const char* what : {"not a multiple of 16", "non-finite records", "no LiDAR scan within",
                           "does not follow the previous frame", "is not a number: 'east'"}) {
    EXPECT_NE(m.find(what), std::string::npos) << what << "\n" << m;
    EXPECT_NE(log.find(what), std::string::npos) << what;
  }
  // The unparseable row is gone before the selection of 31 rows (0..30),
  // the duplicate after it: 30 frames.
  EXPECT_EQ(JsonNumber(m, "frames"), 30);
  EXPECT_NE(Read(out / "report.html").find("bad input"), std::string::npos);
}

// dataset.on_bad_frame: fail stops at the first broken item, names it, exits
// 2 and writes nothing.
TEST(SlamE2E, BrokenInputFailsUnderFail) {
  ASSERT_FALSE(Sequence().empty());
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"truncated", "not a multiple of 16"},          {"nan", "non-finite records"},
      {"noscan", "no LiDAR scan within"},             {"duplicate", "does not follow the previous frame"},
      {"badrow", "is not a number: 'east'"}};
  for (const auto& [kind, message] : cases) {
    const fs::path seq = BrokenCopy("seq_fail_" + kind, {kind});
    const fs::path out = kWork / ("run_fail_" + kind), err = kWork / ("run_fail_" + kind + ".txt");
    fs::remove_all(out);
    EXPECT_EQ(RunCmd(Slam(out, "--set dataset.last_frame=30 --set dataset.on_bad_frame=fail", seq) + " 2>" +
                     err.string()),
              2)
        << kind;
    const std::string text = Read(err);
    EXPECT_NE(text.find(message), std::string::npos) << kind << ": " << text;
    // A row the parser cannot read is named by file and line, like any other.
    if (kind != "badrow") {
      EXPECT_NE(text.find("on_bad_frame is fail"), std::string::npos) << kind << ": " << text;
    }
    EXPECT_FALSE(fs::exists(out)) << kind;
    for (const auto& e : fs::directory_iterator(kWork))
      EXPECT_EQ(e.path().filename().string().find("run_fail_" + kind + ".partial"), std::string::npos);
  }
}

// SIGINT / SIGTERM stop the run between frames: exit 128 + signal, a line
// saying so, no output folder and no staging folder left.
TEST(SlamE2E, SignalStopsCleanly) {
  ASSERT_FALSE(Sequence().empty());
  for (const auto& [sig, code] : {std::pair<const char*, int>{"INT", 130}, {"TERM", 143}}) {
    const fs::path out = kWork / (std::string("run_signal_") + sig), err = kWork / (std::string("signal_") + sig + ".txt");
    fs::remove_all(out);
    // Started in the background, signalled once it is past the ego-vehicle search.
    const std::string cmd = "(" + Slam(out) + " 2>" + err.string() + " & pid=$!; sleep 4; kill -" + sig +
                            " $pid; wait $pid)";
    EXPECT_EQ(RunCmd(cmd), code) << sig;
    const std::string text = Read(err);
    EXPECT_NE(text.find(std::string("stopped by SIG") + sig), std::string::npos) << text;
    EXPECT_FALSE(fs::exists(out));
    for (const auto& e : fs::directory_iterator(kWork))
      EXPECT_EQ(e.path().filename().string().find(std::string("run_signal_") + sig + ".partial"), std::string::npos);
  }
}

// --checkpoint-every / --resume: a run killed outright (SIGKILL) after its
// first checkpoint and resumed gives the uninterrupted run's trajectory,
// keyframes and map byte for byte, on the whole CI sequence (loop closing
// on). The checkpoint folder goes once the run completes; a broken or
// missing checkpoint, or a new run over one, is refused naming the file.
TEST(SlamE2E, ResumedRunMatchesTheUninterruptedOne) {
  ASSERT_FALSE(Sequence().empty());
  const fs::path ref = kWork / "run_ckpt_ref", out = kWork / "run_ckpt";
  const fs::path ckpt = kWork / "run_ckpt.checkpoint" / "checkpoint.bin", err = kWork / "run_ckpt.txt";
  fs::remove_all(out);
  fs::remove_all(ckpt.parent_path());
  ASSERT_EQ(RunCmd(Slam(ref)), 0);
  // Killed as soon as the first checkpoint (after frame 40) is in place.
  const std::string killed = "(" + Slam(out, "--checkpoint-every 40") + " 2>" + err.string() +
                             " & pid=$!; while [ ! -f " + ckpt.string() +
                             " ] && kill -0 $pid 2>/dev/null; do sleep 0.05; done; kill -KILL $pid; wait $pid)";
  EXPECT_EQ(RunCmd(killed), 137);
  ASSERT_TRUE(fs::exists(ckpt));
  EXPECT_FALSE(fs::exists(out / "trajectory_tum.txt"));
  const std::string saved = Read(ckpt);

  // A new run over it is refused; so are a damaged and a missing checkpoint.
  EXPECT_EQ(RunCmd(Slam(out).substr(0, Slam(out).find(" --overwrite")) + " --quiet 2>" + err.string()), 2);
  EXPECT_NE(Read(err).find("--resume"), std::string::npos) << Read(err);
  const fs::path broken = kWork / "run_ckpt_broken";
  fs::remove_all(broken.string() + ".checkpoint");
  fs::create_directories(broken.string() + ".checkpoint");
  std::ofstream(broken.string() + ".checkpoint/checkpoint.bin", std::ios::binary) << saved.substr(0, saved.size() / 2);
  const std::string resume_bin = (kBin / "hdpv_slam").string() + " --quiet --resume ";
  EXPECT_EQ(RunCmd(resume_bin + broken.string() + " 2>" + err.string()), 2);
  EXPECT_NE(Read(err).find("checksum mismatch"), std::string::npos) << Read(err);
  EXPECT_FALSE(fs::exists(broken));
  EXPECT_EQ(RunCmd(resume_bin + (kWork / "run_ckpt_none").string() + " 2>" + err.string()), 2);
  EXPECT_NE(Read(err).find("checkpoint not found"), std::string::npos) << Read(err);

  ASSERT_EQ(RunCmd(resume_bin + out.string()), 0);
  for (const char* f : {"trajectory_tum.txt", "keyframes_tum.txt", "map.ply", "lost_frames.txt"})
    EXPECT_EQ(Read(out / f), Read(ref / f)) << f;
  EXPECT_GT(Read(ref / "trajectory_tum.txt").size(), 5000u);
  const std::string m = Read(out / "metrics.json");
  EXPECT_EQ(JsonNumber(m, "resumed_at_frame"), 40) << m;
  EXPECT_EQ(JsonNumber(m, "ate_rmse_m"), JsonNumber(Read(ref / "metrics.json"), "ate_rmse_m"));
  // run.log holds the frames before the checkpoint too.
  const std::string log = Read(out / "run.log");
  EXPECT_NE(log.find("dataset "), std::string::npos);
  EXPECT_NE(log.find("resuming from"), std::string::npos);
  EXPECT_FALSE(fs::exists(ckpt.parent_path()));
}

TEST(SlamE2E, GroundTruthDepthNeedsDepthGtAndRunsWithIt) {
  ASSERT_FALSE(Sequence().empty());
  const fs::path seq = kWork / "seq_nodepth";
  fs::remove_all(seq);
  fs::create_directories(seq);
  for (const auto& e : fs::directory_iterator(Sequence())) {
    const auto name = e.path().filename();
    if (name == "depth_gt") continue;
    if (name == "LidarData" || name == "PanoramicImages") fs::create_directory_symlink(e.path(), seq / name);
    else fs::copy(e.path(), seq / name, fs::copy_options::recursive);
  }
  const fs::path out = kWork / "run_oracle";
  fs::remove_all(out);
  const fs::path log = kWork / "oracle_err.txt";
  EXPECT_EQ(RunCmd(Slam(out, "--set depth.ground_truth_depth=true", seq) + " 2>" + log.string()), 2);
  EXPECT_NE(Read(log).find("depth_gt"), std::string::npos) << Read(log);
  EXPECT_FALSE(fs::exists(out));
  ASSERT_EQ(RunCmd(Slam(out, "--set depth.ground_truth_depth=true --set dataset.last_frame=30")), 0);
  const std::string m = Read(out / "metrics.json");
  EXPECT_EQ(JsonNumber(m, "frames_lost"), 0);
  EXPECT_LT(JsonNumber(m, "ate_rmse_m"), 0.1);
}

// hdpv_depth on three frames: PanoDARS's own OR_t gives depth to features the
// baseline leaves without (before commit efce4ff the tool intersected PanoDARS's mask
// with the baseline's before counting, and reported none).
TEST(SlamE2E, DepthToolCountsEachMethodsOwnFeatures) {
  ASSERT_FALSE(Sequence().empty());
  const fs::path out = kWork / "depth_tool";
  fs::create_directories(out);
  const std::string base = (kBin / "hdpv_depth").string() + " --dataset " + Sequence().string() +
                           " --frames 0:60:30 --model " + (kSrc / "data/models/panodars_net.bin").string();
  ASSERT_EQ(RunCmd(base + " --method interp --json " + (out / "interp.json").string() + " > /dev/null 2>&1"), 0);
  ASSERT_EQ(RunCmd(base + " --method panodars --stages 1 --json " + (out / "pd.json").string() + " > /dev/null 2>&1"), 0);
  const std::string interp = Read(out / "interp.json"), pd = Read(out / "pd.json");
  const double f_interp = JsonNumber(interp, "features_with_depth"), f_pd = JsonNumber(pd, "features_with_depth");
  const double only_pd = JsonNumber(pd, "features_only_this_method"), only_interp = JsonNumber(pd, "features_only_interp");
  std::printf("hdpv_depth: features with depth interp %.1f, PanoDARS %.1f (%.1f only PanoDARS, %.1f only interp)\n",
              f_interp, f_pd, only_pd, only_interp);
  EXPECT_GT(f_interp, 50);
  EXPECT_GT(only_pd, 5);
  // The counts are consistent: PanoDARS = interp + only PanoDARS - only interp.
  EXPECT_NEAR(f_pd, f_interp + only_pd - only_interp, 0.01);  // per-frame means, 6 digits in the JSON
  EXPECT_GT(JsonNumber(pd, "feature_depth_mae_m"), 0);
}

}  // namespace
