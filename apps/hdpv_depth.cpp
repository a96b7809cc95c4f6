// hdpv_depth: densify a sequence's LiDAR with the interpolation baseline or
// PanoDARS and measure the depth against depth_gt (docs/panodars.md).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "hdpv/core/config.h"
#include "hdpv/core/error.h"
#include "hdpv/core/fs.h"
#include "hdpv/core/logging.h"
#include "hdpv/core/memory.h"
#include "hdpv/core/progress.h"
#include "hdpv/depth/depth_accuracy.h"
#include "hdpv/depth/interpolation_densifier.h"
#include "hdpv/depth/panodars.h"
#include "hdpv/depth/projection.h"
#include "hdpv/features/feature_extractor.h"
#include "hdpv/io/yuto_dataset.h"

namespace {

using namespace hdpv;

struct FrameRange {
  int first = 0, last = -1, step = 1;
};

FrameRange ParseFrames(const std::string& s) {
  FrameRange r;
  if (s.empty()) return r;
  int a = 0, b = 0, c = 1;
  char tail = 0;
  const int n = std::sscanf(s.c_str(), "%d:%d:%d%c", &a, &b, &c, &tail);
  HDPV_INPUT_CHECK((n == 2 || n == 3) && a >= 0 && b >= a && c >= 1,
                   "--frames: expected A:B[:STEP] with 0 <= A <= B, STEP >= 1, got '" << s << "'");
  return {a, b, n == 3 ? c : 1};
}

// world_from_cam at time t from the ground truth (linear / slerp between frames).
geometry::Rigid3d PoseAt(const std::vector<double>& ts, const std::vector<geometry::Rigid3d>& poses,
                         double t) {
  if (t <= ts.front()) return poses.front();
  if (t >= ts.back()) return poses.back();
  const size_t k = static_cast<size_t>(std::upper_bound(ts.begin(), ts.end(), t) - ts.begin()) - 1;
  const double a = (t - ts[k]) / std::max(1e-12, ts[k + 1] - ts[k]);
  return geometry::Rigid3d(poses[k].rotation.slerp(a, poses[k + 1].rotation),
                           (1 - a) * poses[k].translation + a * poses[k + 1].translation);
}

cv::Mat Colour(const cv::Mat& depth_m) {
  // Inverse depth (2 m = top of the map) keeps near structure readable; black = no depth.
  cv::Mat v(depth_m.size(), CV_8U, cv::Scalar(0)), out;
  for (int r = 0; r < depth_m.rows; ++r)
    for (int c = 0; c < depth_m.cols; ++c) {
      const float d = depth_m.at<float>(r, c);
      if (d > 0) v.at<uint8_t>(r, c) = cv::saturate_cast<uint8_t>(1 + 254 * (2.0 / std::max(d, 2.f)));
    }
  cv::applyColorMap(v, out, cv::COLORMAP_TURBO);
  out.setTo(cv::Scalar(0, 0, 0), v == 0);
  return out;
}

cv::Mat ErrorColour(const cv::Mat& est, const cv::Mat& gt, const cv::Mat& mask) {
  cv::Mat v(est.size(), CV_8U, cv::Scalar(0)), out;
  for (int r = 0; r < est.rows; ++r)
    for (int c = 0; c < est.cols; ++c)
      if (mask.at<uint8_t>(r, c) && gt.at<float>(r, c) > 0 && est.at<float>(r, c) > 0)
        v.at<uint8_t>(r, c) = cv::saturate_cast<uint8_t>(
            1 + 254 * std::min(1.f, std::abs(est.at<float>(r, c) - gt.at<float>(r, c)) / 2.f));
  cv::applyColorMap(v, out, cv::COLORMAP_INFERNO);
  out.setTo(cv::Scalar(0, 0, 0), v == 0);
  return out;
}

void Label(cv::Mat& img, const std::string& text) {
  cv::putText(img, text, {6, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(255, 255, 255), 2);
  cv::putText(img, text, {6, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1);
}

// A .npy file (NumPy format 1.0) of a CV_32F, CV_8U or CV_8UC3 matrix, for
// analysis outside the tool.
void WriteNpy(const std::filesystem::path& path, const cv::Mat& m) {
  HDPV_CHECK(m.isContinuous() && (m.type() == CV_32F || m.type() == CV_8U || m.type() == CV_8UC3),
             "WriteNpy: unsupported matrix");
  std::string header = std::string("{'descr': '") + (m.depth() == CV_32F ? "<f4" : "|u1") +
                       "', 'fortran_order': False, 'shape': (" + std::to_string(m.rows) + ", " +
                       std::to_string(m.cols) + (m.channels() == 3 ? ", 3), }" : "), }");
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  core::WriteFileAtomically(path, [&](std::ostream& os) {
    os.write("\x93NUMPY\x01\x00", 8);
    const uint16_t len = static_cast<uint16_t>(header.size());
    os.put(static_cast<char>(len & 0xff));
    os.put(static_cast<char>(len >> 8));
    os << header;
    os.write(reinterpret_cast<const char*>(m.data), static_cast<std::streamsize>(m.total() * m.elemSize()));
  });
}

// depth_gt at a feature: the nearest pixel's (the ground truth is per pixel;
// interpolating it across a depth edge would invent a surface).
float GroundTruthAt(const cv::Mat& depth_gt, const geometry::EquirectCamera& camera,
                    const Eigen::Vector2d& uv) {
  if (!std::isfinite(uv.x()) || !std::isfinite(uv.y())) return 0.f;
  const float g = depth_gt.at<float>(camera.Row(uv.y()), camera.Col(uv.x()));
  return std::isfinite(g) && g > 0 ? g : 0.f;
}

// Depth error at ORB features: the pixel statistics plus the share of gross
// errors (> 5 % of the range), the ones that make a wrong map point.
struct FeatureErrors {
  depth::DepthErrorSums sums;
  size_t gross = 0;
  void Add(double est, double gt) {
    sums.Add(est, gt);
    if (std::abs(est - gt) > 0.05 * gt) ++gross;
  }
  double GrossShare() const { return sums.count() ? static_cast<double>(gross) / sums.count() : 0.0; }
};

void PrintFeatures(std::ostream& os, const char* name, const FeatureErrors& f) {
  const depth::DepthErrorStats s = f.sums.Stats();
  os << std::fixed << std::setprecision(3) << name << ": MAE " << s.mae_m << " m, AbsRel " << s.absrel
     << ", bias " << std::showpos << 100.0 * s.relbias << std::noshowpos
     << " %, > 5 % off: " << std::setprecision(1) << 100.0 * f.GrossShare() << " % (" << s.pixels
     << " features)\n"
     << std::setprecision(3);
}

void Print(std::ostream& os, const char* name, const depth::DepthErrorStats& s) {
  os << std::fixed << std::setprecision(3) << name << ": MAE " << s.mae_m << " m, RMSE " << s.rmse_m
     << " m, AbsRel " << s.absrel << ", bias " << std::showpos << 100.0 * s.relbias << std::noshowpos
     << " %, delta<1.25 " << s.delta1 << " (" << s.pixels << " px)\n";
}

struct DepthToolArgs {
  std::string dataset_dir, method = "interp", frames, json_path, png_dir, npy_dir;
  depth::PanoDarsOptions pd;
  depth::InterpolationOptions interp;
  depth::ProjectionOptions projection;
  int band_px = 8;
  int extra_scans = 0;
  bool gt_motion = true;
  std::vector<std::string> sets;
  // Which PanoDARS flags the command line gave: they win over --set.
  bool stages_given = false, model_given = false, pso_particles_given = false, pso_iterations_given = false;
  bool panodars() const { return method == "panodars"; }
};

// The command line into *args. Returns the exit code when the tool stops here
// (--help: 0, a parse error: 2, CLI11 having printed why).
std::optional<int> ParseArgs(int argc, char** argv, DepthToolArgs* args) {
  CLI::App app{
      "Densify LiDAR depth of a YUTO-layout sequence and measure it against depth_gt inside OR_t "
      "and in a band around it.",
      "hdpv_depth"};
  DepthToolArgs& a = *args;
  app.add_option("--dataset", a.dataset_dir, "sequence folder (YUTO layout, with depth_gt/)")->required();
  app.add_option("--method", a.method, "interp | panodars")->check(CLI::IsMember({"interp", "panodars"}));
  app.add_option("--stages", a.pd.stages, "PanoDARS stages: 1 (correction) or 2 (+ PSO)");
  app.add_option("--model", a.pd.model, "PanoDARS weights");
  app.add_option("--pso-particles", a.pd.pso.particles, "PSO swarm size");
  app.add_option("--pso-iterations", a.pd.pso.iterations, "PSO iterations");
  app.add_option("--frames", a.frames, "A:B[:STEP], frame indices, B inclusive (default all)");
  app.add_option("--band-px", a.band_px, "width of the band around OR_t that is also scored (pixels)");
  app.add_option("--extra-scans", a.extra_scans,
                 "also project this many previous and next scans (dataset.extra_scans)")
      ->check(CLI::Range(0, 16));
  app.add_option("--gt-motion", a.gt_motion, "move each scan to the image time with the ground-truth poses");
  app.add_option("--json", a.json_path, "write the summary as JSON");
  app.add_option("--png-dir", a.png_dir, "write colour-mapped depth strips per frame");
  app.add_option(
      "--npy-dir", a.npy_dir,
      "write each frame's arrays as .npy (image, depth_gt, sparse, samples, features, interp + OR_t; "
      "PanoDARS: network, stages, OR_t)");
  app.add_option("--set", a.sets,
                 "override an option: panodars.KEY=VALUE or interp.KEY=VALUE (keys as in a config's "
                 "depth.densifier section), projection.KEY=VALUE (depth.projection); repeatable, the flags "
                 "above win");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  a.stages_given = app.count("--stages") > 0;
  a.model_given = app.count("--model") > 0;
  a.pso_particles_given = app.count("--pso-particles") > 0;
  a.pso_iterations_given = app.count("--pso-iterations") > 0;
  return std::nullopt;
}

// --set panodars.KEY=VALUE / interp.KEY=VALUE / projection.KEY=VALUE into args->pd,
// args->interp and args->projection.
void ApplySetOverrides(DepthToolArgs* args) {
  if (args->sets.empty()) return;
  // Flags given on the command line are applied again after the overrides.
  const depth::PanoDarsOptions from_flags = args->pd;
  YAML::Node root;
  for (const std::string& a : args->sets) core::ApplyOverride(root, a);
  for (auto it = root.begin(); it != root.end(); ++it) {
    const std::string section = it->first.as<std::string>();
    HDPV_INPUT_CHECK(section == "panodars" || section == "interp" || section == "projection",
                     "--set " << section << ".*: the sections are panodars, interp and projection");
  }
  core::ReadOptions(root["panodars"], "--set", args->pd, "panodars");
  core::ReadOptions(root["interp"], "--set", args->interp, "interp");
  core::ReadOptions(root["projection"], "--set", args->projection, "projection");
  if (args->stages_given) args->pd.stages = from_flags.stages;
  if (args->model_given) args->pd.model = from_flags.model;
  if (args->pso_particles_given) args->pd.pso.particles = from_flags.pso.particles;
  if (args->pso_iterations_given) args->pd.pso.iterations = from_flags.pso.iterations;
}

// The sequence, its ground-truth motion and the frames selected (first..last
// inclusive, every step-th).
struct Sequence {
  io::YutoDataset dataset;
  std::vector<double> ts;
  std::vector<geometry::Rigid3d> poses;
  int first = 0, last = 0, step = 1;
};

Sequence OpenSequence(const DepthToolArgs& args) {
  const FrameRange range = ParseFrames(args.frames);
  io::DatasetOptions dopt;
  dopt.path = args.dataset_dir;
  dopt.extra_scans = args.extra_scans;
  io::YutoDataset dataset = io::YutoDataset::Open(dopt);
  std::vector<double> ts = dataset.Timestamps();
  std::vector<geometry::Rigid3d> poses = dataset.GroundTruthPoses();
  const int last = range.last < 0 ? static_cast<int>(dataset.size()) - 1
                                  : std::min(range.last, static_cast<int>(dataset.size()) - 1);
  HDPV_INPUT_CHECK(range.first <= last,
                   "--frames: " << args.frames << " selects no frame of " << dataset.size());
  return {std::move(dataset), std::move(ts), std::move(poses), range.first, last, range.step};
}

// The frame's scans projected onto its panorama.
depth::SparseDepth ProjectFrame(const Sequence& seq, const io::Frame& frame,
                                const geometry::EquirectCamera& camera, bool gt_motion,
                                const depth::ProjectionOptions& options) {
  std::vector<depth::ScanInput> scans;
  for (const io::LidarScan& scan : frame.scans) {
    depth::ScanInput in{scan.points, seq.dataset.cam_from_lidar()};
    if (gt_motion) {  // cam(t_image) <- cam(t_scan) <- lidar
      const geometry::Rigid3d cam_t_from_cam_s = PoseAt(seq.ts, seq.poses, frame.timestamp_s).Inverse() *
                                                 PoseAt(seq.ts, seq.poses, scan.timestamp_ns * 1e-9);
      in.cam_from_lidar = cam_t_from_cam_s * seq.dataset.cam_from_lidar();
    }
    scans.push_back(in);
  }
  return depth::ProjectScans(scans, camera, options);
}

// One frame's depth: the projected scans, the method's map, the interpolation
// baseline's (the same map for interp runs), PanoDARS's intermediates and the
// times taken.
struct FrameDepth {
  depth::SparseDepth sparse;
  depth::DenseDepth dense;
  depth::DenseDepth base;  // the baseline, for the common pixels and the strips
  depth::PanoDarsResult pr;
  double projection_ms = 0, densify_ms = 0;
};

// panodars: null for interp runs.
FrameDepth DensifyFrame(const Sequence& seq, const io::Frame& frame, const geometry::EquirectCamera& camera,
                        const DepthToolArgs& args, depth::PanoDarsDensifier* panodars,
                        depth::InterpolationDensifier& baseline) {
  FrameDepth d;
  core::Stopwatch sw;
  d.sparse = ProjectFrame(seq, frame, camera, args.gt_motion, args.projection);
  d.projection_ms = sw.ElapsedMs();
  sw.Reset();
  if (panodars) {
    d.pr = panodars->Run(frame.image, d.sparse,
                         /*intermediates=*/!args.png_dir.empty() || !args.npy_dir.empty());
    d.dense = d.pr.depth;
  } else {
    d.dense = baseline.Densify(frame.image, d.sparse);
  }
  d.densify_ms = sw.ElapsedMs();
  d.base = panodars ? baseline.Densify(frame.image, d.sparse) : d.dense;
  return d;
}

// The sums and counters over the frames measured.
struct DepthTally {
  depth::DepthErrorSums in_or, band, common_pd, common_interp;
  size_t returns = 0;
  double ms = 0, net_ms = 0, s1_ms = 0, s2_ms = 0, proj_ms = 0, pso_before = 0, pso_after = 0;
  size_t features_with_depth = 0, features_total = 0, or_pixels = 0, n = 0, skipped = 0;
  size_t features_only_method = 0, features_only_interp = 0;  // PanoDARS runs: depth from one of the two only
  FeatureErrors feat_err, feat_err_only, feat_err_both, feat_err_both_interp;

  void AddFrame(const io::Frame& frame, const geometry::EquirectCamera& camera, const FrameDepth& d,
                const features::FrameFeatures& f, int band_px, bool panodars) {
    proj_ms += d.projection_ms;
    returns += d.sparse.samples.size();
    ms += d.densify_ms;
    if (panodars) {
      net_ms += d.pr.timings.network_ms;
      s1_ms += d.pr.timings.stage1_ms;
      s2_ms += d.pr.timings.stage2_ms;
      pso_before += d.pr.timings.pso_loss_initial;
      pso_after += d.pr.timings.pso_loss_final;
      AddCommonPixels(d, frame.depth_gt);
    }
    const depth::DepthAccuracy acc = depth::EvaluateDepth(d.dense, frame.depth_gt, band_px);
    in_or.Merge(acc.in_or);
    band.Merge(acc.band);
    or_pixels += acc.or_pixels;
    AddFeatures(frame, camera, d, f, panodars);
    ++n;
  }

  // PanoDARS runs: both maps scored on the pixels inside both OR_t.
  void AddCommonPixels(const FrameDepth& d, const cv::Mat& depth_gt) {
    // A fresh mask: `a.or_mask = dense.or_mask & base.or_mask` would write the
    // intersection into the buffer `a` shares with dense.or_mask (cv::Mat
    // assignment from an expression reuses a matching buffer).
    cv::Mat common_mask;
    cv::bitwise_and(d.dense.or_mask, d.base.or_mask, common_mask);
    depth::DenseDepth a = d.dense, b2 = d.base;
    a.or_mask = common_mask;
    b2.or_mask = common_mask;
    common_pd.Merge(depth::EvaluateDepth(a, depth_gt, 0).in_or);
    common_interp.Merge(depth::EvaluateDepth(b2, depth_gt, 0).in_or);
  }

  void AddFeatures(const io::Frame& frame, const geometry::EquirectCamera& camera, const FrameDepth& d,
                   const features::FrameFeatures& f, bool panodars) {
    features_total += f.uv.size();
    for (const Eigen::Vector2d& uv : f.uv) {
      const float d_mine = depth::SampleDepth(d.dense, uv);
      const bool mine = d_mine > 0;
      const float gt = GroundTruthAt(frame.depth_gt, camera, uv);
      features_with_depth += mine ? 1 : 0;
      if (mine && gt > 0) feat_err.Add(d_mine, gt);
      if (panodars) {
        const float d_theirs = depth::SampleDepth(d.base, uv);
        const bool theirs = d_theirs > 0;
        features_only_method += mine && !theirs ? 1 : 0;
        features_only_interp += theirs && !mine ? 1 : 0;
        if (gt <= 0) continue;
        if (mine && !theirs) feat_err_only.Add(d_mine, gt);
        if (mine && theirs) {
          feat_err_both.Add(d_mine, gt);
          feat_err_both_interp.Add(d_theirs, gt);
        }
      }
    }
  }
};

// Frame i's arrays as <npy_dir>/<i, 6 digits>_<name>.npy.
void WriteNpyArrays(const std::string& npy_dir, int i, const io::Frame& frame, const FrameDepth& d,
                    const features::FrameFeatures& f, bool panodars) {
  char stem[32];
  std::snprintf(stem, sizeof(stem), "%06d_", i);
  const std::filesystem::path dir(npy_dir);
  auto put = [&](const char* name, const cv::Mat& m) {
    if (!m.empty()) WriteNpy(dir / (std::string(stem) + name + ".npy"), m);
  };
  put("image", frame.image);
  put("depth_gt", frame.depth_gt);
  put("sparse", d.sparse.range);
  cv::Mat samples(static_cast<int>(d.sparse.samples.size()), 3, CV_32F);  // u, v (continuous), range
  for (size_t k = 0; k < d.sparse.samples.size(); ++k) {
    samples.at<float>(static_cast<int>(k), 0) = d.sparse.samples[k].uv.x();
    samples.at<float>(static_cast<int>(k), 1) = d.sparse.samples[k].uv.y();
    samples.at<float>(static_cast<int>(k), 2) = d.sparse.samples[k].range_m;
  }
  if (!samples.empty()) put("samples", samples);
  cv::Mat uvs(static_cast<int>(f.uv.size()), 2, CV_32F);  // ORB features, u, v
  for (size_t k = 0; k < f.uv.size(); ++k) {
    uvs.at<float>(static_cast<int>(k), 0) = static_cast<float>(f.uv[k].x());
    uvs.at<float>(static_cast<int>(k), 1) = static_cast<float>(f.uv[k].y());
  }
  if (!uvs.empty()) put("features", uvs);
  put("interp", d.base.range);
  put("interp_or", d.base.or_mask);
  if (panodars) {
    put("network", d.pr.network);
    put("stage1", d.pr.stage1);
    put("stage2", d.pr.stage2);
    put("panodars", d.dense.range);
    put("panodars_or", d.dense.or_mask);
  }
}

// Frame i as <png_dir>/<method>_<i, 6 digits>.png: the colour-mapped depth
// panels stacked, each cut to the rows the LiDAR covers (16 rows of margin).
void WritePngStrip(const std::string& png_dir, const std::string& method, int i, const io::Frame& frame,
                   const FrameDepth& d, bool panodars) {
  int r0 = frame.image.rows, r1 = 0;
  for (const auto& s : d.sparse.samples) {
    r0 = std::min(r0, s.row);
    r1 = std::max(r1, s.row + 1);
  }
  r0 = std::max(0, r0 - 16);
  r1 = std::min(frame.image.rows, std::max(r0 + 1, r1 + 16));
  const cv::Range rows(r0, r1);
  cv::Mat sp;
  cv::dilate(d.sparse.range, sp, cv::Mat::ones(3, 3, CV_8U));
  cv::Mat base_or;
  d.base.range.copyTo(base_or, d.base.or_mask);
  std::vector<std::pair<std::string, cv::Mat>> panels = {{"image", frame.image},
                                                         {"sparse LiDAR (dilated)", Colour(sp)},
                                                         {"interpolation (OR_t)", Colour(base_or)},
                                                         {"ground truth", Colour(frame.depth_gt)}};
  if (panodars) {
    panels.push_back({"network", Colour(d.pr.network)});
    cv::Mat s1;
    d.pr.stage1.copyTo(s1, d.dense.or_mask);  // intermediates: stage1 is set
    panels.push_back({"PanoDARS stage 1", Colour(s1)});
    if (!d.pr.stage2.empty()) panels.push_back({"PanoDARS stage 2", Colour(d.pr.stage2)});
  }
  panels.push_back(
      {"|error| of " + method + " (0..2 m)", ErrorColour(d.dense.range, frame.depth_gt, d.dense.or_mask)});
  cv::Mat strip;
  for (auto& [name, img] : panels) {
    cv::Mat p = img.rowRange(rows).clone();
    Label(p, name);
    strip.push_back(p);
  }
  std::vector<uint8_t> buf;
  cv::imencode(".png", strip, buf);
  char stem[64];
  std::snprintf(stem, sizeof(stem), "%s_%06d.png", method.c_str(), i);
  core::WriteFileAtomically(std::filesystem::path(png_dir) / stem, [&](std::ostream& os) {
    os.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size()));
  });
}

// Densifies and scores the selected frames, writing the arrays and strips
// asked for; a frame that cannot be loaded or has no depth_gt is skipped
// (named on stderr).
DepthTally MeasureFrames(const DepthToolArgs& args, const Sequence& seq) {
  std::unique_ptr<depth::PanoDarsDensifier> panodars;
  if (args.panodars()) panodars = std::make_unique<depth::PanoDarsDensifier>(args.pd);
  depth::InterpolationDensifier baseline(args.interp);
  const features::FeatureExtractor extractor{features::FeatureExtractorOptions()};
  if (!args.png_dir.empty()) core::MakeDirectories(args.png_dir, "--png-dir");
  if (!args.npy_dir.empty()) core::MakeDirectories(args.npy_dir, "--npy-dir");
  DepthTally tally;
  core::Progress progress("hdpv_depth", static_cast<size_t>((seq.last - seq.first) / seq.step + 1), true);
  for (int i = seq.first; i <= seq.last; i += seq.step) {
    std::string error;
    const std::optional<io::Frame> frame = seq.dataset.Load(static_cast<size_t>(i), &error);
    if (!frame || frame->depth_gt.empty()) {
      std::cerr << "hdpv_depth: frame " << i << " skipped: " << (frame ? "no depth_gt" : error) << "\n";
      ++tally.skipped;
      continue;
    }
    const geometry::EquirectCamera camera(frame->image.cols, frame->image.rows);
    const FrameDepth d = DensifyFrame(seq, *frame, camera, args, panodars.get(), baseline);
    const features::FrameFeatures f = extractor.Extract(frame->image);
    tally.AddFrame(*frame, camera, d, f, args.band_px, panodars != nullptr);
    if (!args.npy_dir.empty()) WriteNpyArrays(args.npy_dir, i, *frame, d, f, panodars != nullptr);
    if (!args.png_dir.empty()) WritePngStrip(args.png_dir, args.method, i, *frame, d, panodars != nullptr);
    progress.Update(tally.n + tally.skipped);
  }
  progress.Finish();
  return tally;
}

// The report on stdout, means per frame.
void PrintSummary(const DepthToolArgs& args, const DepthTally& t) {
  const bool panodars = args.panodars();
  const size_t n = t.n;
  const double fn = static_cast<double>(n);
  std::ostringstream report;
  report << "hdpv_depth: " << args.method << (panodars ? " stages " + std::to_string(args.pd.stages) : "")
         << ", " << n << " frames of " << args.dataset_dir << "\n";
  Print(report, "OR_t", t.in_or.Stats());
  Print(report, "band", t.band.Stats());
  if (panodars) {
    Print(report, "pixels in both OR_t, PanoDARS", t.common_pd.Stats());
    Print(report, "pixels in both OR_t, interp  ", t.common_interp.Stats());
  }
  report << "LiDAR returns per frame " << t.returns / n << "; OR_t pixels per frame " << t.or_pixels / n
         << "; ORB features with depth per frame " << t.features_with_depth / fn << " of "
         << t.features_total / fn;
  if (panodars)
    report << " (" << t.features_only_method / fn << " that interp leaves without, "
           << t.features_only_interp / fn << " that only interp gives depth)";
  report << "\n";
  PrintFeatures(report, "depth at ORB features", t.feat_err);
  if (panodars) {
    PrintFeatures(report, "  features with depth from both, PanoDARS", t.feat_err_both);
    PrintFeatures(report, "  features with depth from both, interp  ", t.feat_err_both_interp);
    PrintFeatures(report, "  features with depth from PanoDARS only ", t.feat_err_only);
  }
  report << "ms per frame: densify " << t.ms / fn << " (network " << t.net_ms / fn << ", stage 1 "
         << t.s1_ms / fn << ", stage 2 " << t.s2_ms / fn << "), projection " << t.proj_ms / fn << "\n";
  if (panodars && args.pd.stages == 2)
    report << "PSO held-out MAE: " << t.pso_before / fn << " -> " << t.pso_after / fn << " m\n";
  std::cout << report.str();
}

// The summary as JSON at args.json_path, means per frame.
void WriteJson(const DepthToolArgs& args, const DepthTally& t) {
  const depth::DepthErrorStats s = t.in_or.Stats(), b = t.band.Stats();
  const double fn = static_cast<double>(t.n);
  core::WriteFileAtomically(args.json_path, [&](std::ostream& os) {
    os << std::setprecision(6) << "{\n  \"method\": \"" << args.method
       << "\",\n  \"stages\": " << (args.panodars() ? args.pd.stages : 0) << ",\n  \"frames\": " << t.n
       << ",\n  \"mae_m\": " << s.mae_m << ",\n  \"rmse_m\": " << s.rmse_m << ",\n  \"absrel\": " << s.absrel
       << ",\n  \"relbias\": " << s.relbias << ",\n  \"delta1\": " << s.delta1
       << ",\n  \"or_pixels_per_frame\": " << t.or_pixels / fn
       << ",\n  \"features_with_depth\": " << t.features_with_depth / fn
       << ",\n  \"features_per_frame\": " << t.features_total / fn
       << ",\n  \"features_only_this_method\": " << t.features_only_method / fn
       << ",\n  \"features_only_interp\": " << t.features_only_interp / fn
       << ",\n  \"feature_depth_mae_m\": " << t.feat_err.sums.Stats().mae_m
       << ",\n  \"feature_depth_relbias\": " << t.feat_err.sums.Stats().relbias
       << ",\n  \"feature_depth_gross_share\": " << t.feat_err.GrossShare()
       << ",\n  \"ms_per_frame\": " << t.ms / fn << ",\n  \"network_ms\": " << t.net_ms / fn
       << ",\n  \"stage1_ms\": " << t.s1_ms / fn << ",\n  \"stage2_ms\": " << t.s2_ms / fn
       << ",\n  \"projection_ms\": " << t.proj_ms / fn << ",\n  \"returns_per_frame\": " << t.returns / fn
       << ",\n  \"common_or\": {\"pixels\": " << t.common_pd.count()
       << ", \"mae_m\": " << t.common_pd.Stats().mae_m
       << ", \"interp_mae_m\": " << t.common_interp.Stats().mae_m << "}"
       << ",\n  \"pso_holdout_mae_before_m\": " << t.pso_before / fn
       << ",\n  \"pso_holdout_mae_after_m\": " << t.pso_after / fn << ",\n  \"band\": {\"mae_m\": " << b.mae_m
       << ", \"rmse_m\": " << b.rmse_m << ", \"absrel\": " << b.absrel << ", \"delta1\": " << b.delta1
       << ", \"pixels\": " << b.pixels << "}\n}\n";
  });
}

}  // namespace

int main(int argc, char** argv) {
  hdpv::core::KeepFreedMemory();
  DepthToolArgs args;
  if (const std::optional<int> exit_code = ParseArgs(argc, argv, &args)) return *exit_code;
  core::SetupLogging({"warn", "", true, ""});
  try {
    ApplySetOverrides(&args);
    args.pd.Check();
    const Sequence seq = OpenSequence(args);
    const DepthTally tally = MeasureFrames(args, seq);
    HDPV_INPUT_CHECK(tally.n > 0, args.dataset_dir << ": no frame with depth_gt in the selection");
    PrintSummary(args, tally);
    if (!args.json_path.empty()) WriteJson(args, tally);
  } catch (const InputError& e) {
    std::cerr << "hdpv_depth: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "hdpv_depth: internal error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
