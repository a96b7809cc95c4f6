// hdpv_depth: densify a sequence's LiDAR with the interpolation baseline or
// PanoDARS and measure the depth against depth_gt (docs/panodars.md).
#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <iomanip>
#include <iostream>
#include <memory>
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
geometry::Rigid3d PoseAt(const std::vector<double>& ts, const std::vector<geometry::Rigid3d>& poses, double t) {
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

void Print(std::ostream& os, const char* name, const depth::DepthErrorStats& s) {
  os << std::fixed << std::setprecision(3) << name << ": MAE " << s.mae_m << " m, RMSE " << s.rmse_m
     << " m, AbsRel " << s.absrel << ", delta<1.25 " << s.delta1 << " (" << s.pixels << " px)\n";
}

}  // namespace

int main(int argc, char** argv) {
  hdpv::core::KeepFreedMemory();
  CLI::App app{"Densify LiDAR depth of a YUTO-layout sequence and measure it against depth_gt inside OR_t "
               "and in a band around it.",
               "hdpv_depth"};
  std::string dataset_dir, method = "interp", frames, json_path, png_dir;
  depth::PanoDarsOptions pd;
  depth::InterpolationOptions interp;
  int band_px = 8;
  bool gt_motion = true;
  app.add_option("--dataset", dataset_dir, "sequence folder (YUTO layout, with depth_gt/)")->required();
  app.add_option("--method", method, "interp | panodars")->check(CLI::IsMember({"interp", "panodars"}));
  app.add_option("--stages", pd.stages, "PanoDARS stages: 1 (correction) or 2 (+ PSO)");
  app.add_option("--model", pd.model, "PanoDARS weights");
  app.add_option("--pso-particles", pd.pso.particles, "PSO swarm size");
  app.add_option("--pso-iterations", pd.pso.iterations, "PSO iterations");
  app.add_option("--frames", frames, "A:B[:STEP], frame indices, B inclusive (default all)");
  app.add_option("--band-px", band_px, "width of the band around OR_t that is also scored (pixels)");
  app.add_option("--gt-motion", gt_motion, "move each scan to the image time with the ground-truth poses");
  app.add_option("--json", json_path, "write the summary as JSON");
  app.add_option("--png-dir", png_dir, "write colour-mapped depth strips per frame");
  std::vector<std::string> sets;
  app.add_option("--set", sets,
                 "override an option: panodars.KEY=VALUE or interp.KEY=VALUE, keys as in a config's "
                 "depth.densifier section (repeatable; the flags above win)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  core::SetupLogging({"warn", "", true});
  try {
    if (!sets.empty()) {
      // Flags given on the command line are applied again after the overrides.
      const depth::PanoDarsOptions from_flags = pd;
      YAML::Node root;
      for (const std::string& a : sets) core::ApplyOverride(root, a);
      for (auto it = root.begin(); it != root.end(); ++it) {
        const std::string section = it->first.as<std::string>();
        HDPV_INPUT_CHECK(section == "panodars" || section == "interp",
                         "--set " << section << ".*: the sections are panodars and interp");
      }
      core::ReadOptions(root["panodars"], "--set", pd, "panodars");
      core::ReadOptions(root["interp"], "--set", interp, "interp");
      if (app.count("--stages")) pd.stages = from_flags.stages;
      if (app.count("--model")) pd.model = from_flags.model;
      if (app.count("--pso-particles")) pd.pso.particles = from_flags.pso.particles;
      if (app.count("--pso-iterations")) pd.pso.iterations = from_flags.pso.iterations;
    }
    pd.Check();
    const FrameRange range = ParseFrames(frames);
    io::DatasetOptions dopt;
    dopt.path = dataset_dir;
    const io::YutoDataset dataset = io::YutoDataset::Open(dopt);
    const std::vector<double> ts = dataset.Timestamps();
    const std::vector<geometry::Rigid3d> poses = dataset.GroundTruthPoses();
    const int last = range.last < 0 ? static_cast<int>(dataset.size()) - 1
                                    : std::min(range.last, static_cast<int>(dataset.size()) - 1);
    HDPV_INPUT_CHECK(range.first <= last, "--frames: " << frames << " selects no frame of " << dataset.size());

    std::unique_ptr<depth::PanoDarsDensifier> panodars;
    if (method == "panodars") panodars = std::make_unique<depth::PanoDarsDensifier>(pd);
    depth::InterpolationDensifier baseline(interp);
    const features::FeatureExtractor extractor{features::FeatureExtractorOptions()};
    if (!png_dir.empty()) std::filesystem::create_directories(png_dir);

    depth::DepthErrorSums in_or, band, common_pd, common_interp;
    size_t returns = 0;
    double ms = 0, net_ms = 0, s1_ms = 0, s2_ms = 0, proj_ms = 0, pso_before = 0, pso_after = 0;
    size_t features_with_depth = 0, features_total = 0, or_pixels = 0, n = 0, skipped = 0;
    size_t features_only_method = 0, features_only_interp = 0;  // PanoDARS runs: depth from one of the two only
    core::Progress progress("hdpv_depth", static_cast<size_t>((last - range.first) / range.step + 1), true);
    for (int i = range.first; i <= last; i += range.step) {
      std::string error;
      const std::optional<io::Frame> frame = dataset.Load(static_cast<size_t>(i), &error);
      if (!frame || frame->depth_gt.empty()) {
        std::cerr << "hdpv_depth: frame " << i << " skipped: " << (frame ? "no depth_gt" : error) << "\n";
        ++skipped;
        continue;
      }
      const geometry::EquirectCamera camera(frame->image.cols, frame->image.rows);
      core::Stopwatch sw;
      std::vector<depth::ScanInput> scans;
      for (const io::LidarScan& scan : frame->scans) {
        depth::ScanInput in{scan.points, dataset.cam_from_lidar()};
        if (gt_motion) {  // cam(t_image) <- cam(t_scan) <- lidar
          const geometry::Rigid3d cam_t_from_cam_s =
              PoseAt(ts, poses, frame->timestamp_s).Inverse() * PoseAt(ts, poses, scan.timestamp_ns * 1e-9);
          in.cam_from_lidar = cam_t_from_cam_s * dataset.cam_from_lidar();
        }
        scans.push_back(in);
      }
      const depth::SparseDepth sparse = depth::ProjectScans(scans, camera, depth::ProjectionOptions());
      proj_ms += sw.ElapsedMs();
      returns += sparse.samples.size();
      sw.Reset();
      depth::DenseDepth dense;
      depth::PanoDarsResult pr;
      if (panodars) {
        pr = panodars->Run(frame->image, sparse, /*intermediates=*/!png_dir.empty());
        dense = pr.depth;
        net_ms += pr.timings.network_ms;
        s1_ms += pr.timings.stage1_ms;
        s2_ms += pr.timings.stage2_ms;
        pso_before += pr.timings.pso_loss_initial;
        pso_after += pr.timings.pso_loss_final;
      } else {
        dense = baseline.Densify(frame->image, sparse);
      }
      ms += sw.ElapsedMs();
      const depth::DepthAccuracy acc = depth::EvaluateDepth(dense, frame->depth_gt, band_px);
      depth::DenseDepth base;  // the baseline, for the common pixels and the strips
      if (panodars) {
        base = baseline.Densify(frame->image, sparse);
        depth::DenseDepth a = dense, b2 = base;
        a.or_mask = dense.or_mask & base.or_mask;
        b2.or_mask = a.or_mask;
        common_pd.Merge(depth::EvaluateDepth(a, frame->depth_gt, 0).in_or);
        common_interp.Merge(depth::EvaluateDepth(b2, frame->depth_gt, 0).in_or);
      } else {
        base = dense;
      }
      in_or.Merge(acc.in_or);
      band.Merge(acc.band);
      or_pixels += acc.or_pixels;
      const features::FrameFeatures f = extractor.Extract(frame->image);
      features_total += f.uv.size();
      for (const Eigen::Vector2d& uv : f.uv) {
        const bool mine = depth::SampleDepth(dense, uv) > 0;
        features_with_depth += mine ? 1 : 0;
        if (panodars) {
          const bool theirs = depth::SampleDepth(base, uv) > 0;
          features_only_method += mine && !theirs ? 1 : 0;
          features_only_interp += theirs && !mine ? 1 : 0;
        }
      }
      ++n;

      if (!png_dir.empty()) {
        int r0 = frame->image.rows, r1 = 0;
        for (const auto& s : sparse.samples) {
          r0 = std::min(r0, s.row);
          r1 = std::max(r1, s.row + 1);
        }
        r0 = std::max(0, r0 - 16);
        r1 = std::min(frame->image.rows, std::max(r0 + 1, r1 + 16));
        const cv::Range rows(r0, r1);
        cv::Mat sp;
        cv::dilate(sparse.range, sp, cv::Mat::ones(3, 3, CV_8U));
        cv::Mat base_or;
        base.range.copyTo(base_or, base.or_mask);
        std::vector<std::pair<std::string, cv::Mat>> panels = {
            {"image", frame->image}, {"sparse LiDAR (dilated)", Colour(sp)},
            {"interpolation (OR_t)", Colour(base_or)}, {"ground truth", Colour(frame->depth_gt)}};
        if (panodars) {
          panels.push_back({"network", Colour(pr.network)});
          cv::Mat s1;
          pr.stage1.copyTo(s1, dense.or_mask);  // intermediates: stage1 is set
          panels.push_back({"PanoDARS stage 1", Colour(s1)});
          if (!pr.stage2.empty()) panels.push_back({"PanoDARS stage 2", Colour(pr.stage2)});
        }
        panels.push_back({"|error| of " + method + " (0..2 m)", ErrorColour(dense.range, frame->depth_gt, dense.or_mask)});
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
      progress.Update(n + skipped);
    }
    progress.Finish();
    HDPV_INPUT_CHECK(n > 0, dataset_dir << ": no frame with depth_gt in the selection");
    const depth::DepthErrorStats s = in_or.Stats(), b = band.Stats();
    const double fn = static_cast<double>(n);
    std::ostringstream report;
    report << "hdpv_depth: " << method << (panodars ? " stages " + std::to_string(pd.stages) : "") << ", " << n
           << " frames of " << dataset_dir << "\n";
    Print(report, "OR_t", s);
    Print(report, "band", b);
    if (panodars) {
      Print(report, "pixels in both OR_t, PanoDARS", common_pd.Stats());
      Print(report, "pixels in both OR_t, interp  ", common_interp.Stats());
    }
    report << "LiDAR returns per frame " << returns / n << "; OR_t pixels per frame " << or_pixels / n << "; ORB features with depth per frame "
           << features_with_depth / fn << " of " << features_total / fn;
    if (panodars)
      report << " (" << features_only_method / fn << " that interp leaves without, " << features_only_interp / fn
             << " that only interp gives depth)";
    report << "\n"
           << "ms per frame: densify " << ms / fn << " (network " << net_ms / fn << ", stage 1 " << s1_ms / fn
           << ", stage 2 " << s2_ms / fn << "), projection " << proj_ms / fn << "\n";
    if (panodars && pd.stages == 2)
      report << "PSO held-out MAE: " << pso_before / fn << " -> " << pso_after / fn << " m\n";
    std::cout << report.str();
    if (!json_path.empty()) {
      core::WriteFileAtomically(json_path, [&](std::ostream& os) {
        os << std::setprecision(6) << "{\n  \"method\": \"" << method << "\",\n  \"stages\": "
           << (panodars ? pd.stages : 0) << ",\n  \"frames\": " << n << ",\n  \"mae_m\": " << s.mae_m
           << ",\n  \"rmse_m\": " << s.rmse_m << ",\n  \"absrel\": " << s.absrel << ",\n  \"delta1\": " << s.delta1
           << ",\n  \"or_pixels_per_frame\": " << or_pixels / fn << ",\n  \"features_with_depth\": "
           << features_with_depth / fn << ",\n  \"features_per_frame\": " << features_total / fn
           << ",\n  \"features_only_this_method\": " << features_only_method / fn
           << ",\n  \"features_only_interp\": " << features_only_interp / fn
           << ",\n  \"ms_per_frame\": " << ms / fn << ",\n  \"network_ms\": " << net_ms / fn
           << ",\n  \"stage1_ms\": " << s1_ms / fn << ",\n  \"stage2_ms\": " << s2_ms / fn
           << ",\n  \"projection_ms\": " << proj_ms / fn << ",\n  \"returns_per_frame\": " << returns / fn
           << ",\n  \"common_or\": {\"pixels\": " << common_pd.count() << ", \"mae_m\": " << common_pd.Stats().mae_m
           << ", \"interp_mae_m\": " << common_interp.Stats().mae_m << "}" << ",\n  \"pso_holdout_mae_before_m\": " << pso_before / fn
           << ",\n  \"pso_holdout_mae_after_m\": " << pso_after / fn << ",\n  \"band\": {\"mae_m\": " << b.mae_m
           << ", \"rmse_m\": " << b.rmse_m << ", \"absrel\": " << b.absrel << ", \"delta1\": " << b.delta1
           << ", \"pixels\": " << b.pixels << "}\n}\n";
      });
    }
  } catch (const InputError& e) {
    std::cerr << "hdpv_depth: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "hdpv_depth: internal error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
