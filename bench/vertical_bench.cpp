// Accuracy and time of features::EstimateVertical on a generated sequence
// against its ground truth (a timed run that prints figures, not a Google
// Benchmark): the up direction the estimator gives, from a prediction
// perturbed by --perturb-deg, against R_gt^T z.
//   vertical_bench --dataset data/generated/seqC_1500 [--step 20] [--perturb-deg 1]
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "hdpv/features/vertical.h"
#include "hdpv/io/trajectory.h"

int main(int argc, char** argv) {
  CLI::App app{"vertical_bench: the up direction from vertical edges, against ground truth"};
  std::string dataset;
  int step = 20, width = 1024;
  double perturb_deg = 1.0, bottom_fraction = 0.2;
  hdpv::features::VerticalOptions o;
  app.add_option("--dataset", dataset, "generated sequence (groundtruth_tum.txt, PanoramicImages/)")->required();
  app.add_option("--step", step, "every n-th frame");
  app.add_option("--perturb-deg", perturb_deg, "prediction = ground truth tilted by this (random axis)");
  app.add_option("--work-width", o.work_width, "LSD width (px)");
  app.add_option("--gate-deg", o.gate_deg, "first gate (deg)");
  app.add_option("--refine-gate-deg", o.refine_gate_deg, "refined gate (deg)");
  app.add_option("--min-length-deg", o.min_length_deg, "shortest voting segment (deg)");
  app.add_option("--bottom-fraction", bottom_fraction, "rows at the bottom masked (vehicle body)");
  CLI11_PARSE(app, argc, argv);
  o.Check();
  const hdpv::io::Trajectory gt = hdpv::io::ReadTumTrajectory(dataset + "/groundtruth_tum.txt");
  std::mt19937 rng(1);
  std::normal_distribution<double> nd;
  std::vector<double> err, ms, pitch, roll;
  int failed = 0;
  for (size_t i = 0; i < gt.size(); i += static_cast<size_t>(step)) {
    char name[64];
    std::snprintf(name, sizeof(name), "/PanoramicImages/pano_%06zu.jpg", i);
    const cv::Mat grey = cv::imread(dataset + name, cv::IMREAD_GRAYSCALE);
    if (grey.empty()) break;
    width = grey.cols;
    const hdpv::geometry::EquirectCamera cam(grey.cols, grey.rows);
    cv::Mat mask(grey.size(), CV_8U, cv::Scalar(255));
    mask.rowRange(grey.rows - static_cast<int>(bottom_fraction * grey.rows), grey.rows).setTo(0);
    const Eigen::Vector3d up = gt[i].world_from_cam.rotation.inverse() * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d axis = Eigen::Vector3d(nd(rng), nd(rng), nd(rng)).normalized();
    const Eigen::Vector3d predicted = Eigen::AngleAxisd(perturb_deg * M_PI / 180, axis) * up;
    const auto t0 = std::chrono::steady_clock::now();
    const hdpv::features::VerticalEstimate e = hdpv::features::EstimateVertical(grey, mask, cam, predicted, o);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    if (!e.ok) {
      ++failed;
      continue;
    }
    err.push_back(std::acos(std::clamp(e.up_in_cam.dot(up), -1.0, 1.0)) * 180 / M_PI);
    const Eigen::Vector3d d = e.up_in_cam - up;  // ~ (pitch about y: -x component, roll about x: y component)
    pitch.push_back(-d.x() * 180 / M_PI);
    roll.push_back(d.y() * 180 / M_PI);
  }
  if (err.empty()) {
    std::printf("no estimate on %d frames\n", failed);
    return 1;
  }
  auto mean = [](const std::vector<double>& v) { double s = 0; for (double x : v) s += x; return s / v.size(); };
  std::vector<double> sorted = err;
  std::sort(sorted.begin(), sorted.end());
  std::printf("%zu frames (%dx%d), %d without estimate; error deg: mean %.3f median %.3f p90 %.3f max %.3f; "
              "bias pitch %.3f roll %.3f deg; %.1f ms/frame\n",
              err.size() + failed, width, width / 2, failed, mean(err), sorted[sorted.size() / 2],
              sorted[sorted.size() * 9 / 10], sorted.back(), mean(pitch), mean(roll), mean(ms));
  return 0;
}
