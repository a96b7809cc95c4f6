// hdpv_project: project one YUTO LiDAR scan into the panorama exactly as the
// dataset's reference script does, one CSV row per input point.
#include <CLI/CLI.hpp>

#include <fmt/format.h>

#include <iostream>
#include <iterator>

#include "hdpv/core/error.h"
#include "hdpv/core/fs.h"
#include "hdpv/core/memory.h"
#include "hdpv/io/yuto_calibration.h"
#include "hdpv/io/yuto_dataset.h"

int main(int argc, char** argv) {
  hdpv::core::KeepFreedMemory();
  CLI::App app{
      "Project a YUTO LiDAR scan (.bin, float32 x y z intensity) into a W x H equirectangular "
      "panorama with the reference MATLAB script's chain and pixel convention.\n"
      "Writes CSV 'index,u,v,range_m': one row per input point, in input order. u, v are "
      "continuous pixels (pixel col covers [col, col+1); u = W - (atan2(y,x)+180)/360 W, "
      "v = atan2(sqrt(x^2+y^2), z)/180 H, in degrees); range_m is the point's distance in the "
      "camera frame. Points with a non-finite field (or at the camera centre) keep their row "
      "with u, v, range_m = nan.",
      "hdpv_project"};
  std::string lcp, ccp, scan, out_path;
  int width = 0, height = 0;
  app.add_option("--lcp", lcp, "LiDAR calibration lidar.lcp")->required();
  app.add_option("--ccp", ccp, "camera calibration camera.ccp")->required();
  app.add_option("--scan", scan, "LiDAR scan .bin")->required();
  app.add_option("--width", width, "panorama width in pixels")->required()->check(CLI::Range(1, 1 << 20));
  app.add_option("--height", height, "panorama height in pixels")->required()->check(CLI::Range(1, 1 << 20));
  app.add_option("--out", out_path, "output CSV (written atomically)")->required();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  try {
    const hdpv::io::YutoCalibration calib = hdpv::io::LoadYutoCalibration(lcp, ccp);
    const auto records = hdpv::io::ReadLidarRecords(scan);
    const auto projected = hdpv::io::ProjectRecords(records, calib, width, height);
    size_t dropped = 0;
    // fmt rather than iostreams: five times faster on million-point scans; it
    // prints NaN as "nan".
    fmt::memory_buffer buf;
    fmt::format_to(std::back_inserter(buf), "index,u,v,range_m\n");
    for (size_t i = 0; i < projected.size(); ++i) {
      const auto& p = projected[i];
      if (!p.valid) ++dropped;
      fmt::format_to(std::back_inserter(buf), "{},{:.6f},{:.6f},{:.6f}\n", i, p.u, p.v, p.range_m);
    }
    hdpv::core::WriteFileAtomically(out_path, [&](std::ostream& out) {
      out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
    });
    std::cerr << "hdpv_project: " << projected.size() << " points, " << dropped
              << " not projected (nan rows) -> " << out_path << "\n";
  } catch (const hdpv::Error& e) {
    std::cerr << "hdpv_project: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "hdpv_project: internal error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
