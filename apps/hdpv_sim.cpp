// hdpv_sim: generate a YUTO-layout sequence (panoramas, LiDAR scans, ground
// truth, depth) from a procedural town. See docs/simulator.md.
#include <CLI/CLI.hpp>

#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "hdpv/core/error.h"
#include "hdpv/core/fs.h"
#include "hdpv/core/logging.h"
#include "hdpv/core/memory.h"
#include "hdpv/sim/options.h"
#include "hdpv/sim/overlay.h"
#include "hdpv/sim/simulator.h"

int main(int argc, char** argv) {
  hdpv::core::KeepFreedMemory();
  std::string presets;
  for (const auto& n : hdpv::sim::PresetNames()) presets += (presets.empty() ? "" : ", ") + n;
  CLI::App app{"Generate a simulated YUTO-layout sequence (Embree-rendered town, tilted 32-beam LiDAR, "
               "panoramic camera, ground truth). Presets: " + presets + ".\n"
               "Same preset, seed and options give identical bytes.",
               "hdpv_sim"};
  std::string preset, out, mode;
  std::uint64_t seed = 1;
  int width = 0, height = 0;
  double length = 0;
  bool overwrite = false, quiet = false;
  std::vector<std::string> sets;
  std::string overlay_seq, overlay_out;
  size_t overlay_frame = 0;
  app.add_option("--preset", preset, "scene/route preset: " + presets);
  app.add_option("--seed", seed, "seed of every random choice (default 1)");
  app.add_option("--out", out, "output sequence folder");
  app.add_option("--width", width, "panorama (or perspective image) width in pixels");
  app.add_option("--height", height, "panorama (or perspective image) height in pixels");
  app.add_option("--length", length, "route length in metres (shortens the long presets)");
  app.add_option("--mode", mode, "panorama or perspective (default: the preset's)");
  app.add_flag("--overwrite", overwrite, "replace an existing output folder");
  app.add_flag("--quiet", quiet, "no progress line");
  app.add_option("--set", sets, "override an option: section.key=value (repeatable), e.g. camera.jpeg_quality=85");
  app.add_option("--overlay", overlay_seq,
                 "instead of generating: draw frame --frame's LiDAR scan of this sequence over its panorama");
  app.add_option("--frame", overlay_frame, "frame index for --overlay");
  app.add_option("--overlay-out", overlay_out, "image written by --overlay (.jpg or .png)");
  try {
    app.parse(argc, argv);
    if (overlay_seq.empty() && (preset.empty() || out.empty()))
      throw CLI::RequiredError("--preset and --out (or --overlay)");
    if (!overlay_seq.empty() && overlay_out.empty()) throw CLI::RequiredError("--overlay-out");
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  hdpv::core::SetupLogging({quiet ? "warn" : "info", "", true, ""});
  if (!overlay_seq.empty()) {
    try {
      const cv::Mat img = hdpv::sim::LidarOverlay(overlay_seq, overlay_frame);
      std::vector<uchar> buf;
      cv::imencode(overlay_out.size() > 4 && overlay_out.substr(overlay_out.size() - 4) == ".png" ? ".png" : ".jpg",
                   img, buf, {cv::IMWRITE_JPEG_QUALITY, 85});
      hdpv::core::WriteFileAtomically(overlay_out, [&](std::ostream& os) {
        os.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size()));
      });
      return 0;
    } catch (const hdpv::InputError& e) {
      std::cerr << "hdpv_sim: " << e.what() << "\n";
      return 2;
    }
  }
  hdpv::sim::SimOptions options;
  try {
    options = hdpv::sim::PresetOptions(preset);
    options.seed = seed;
    if (!mode.empty()) options.mode = mode;
    if (length > 0) options.route.length_m = length;
    if (options.mode == "perspective") {
      if (width > 0) options.perspective.width = width;
      if (height > 0) options.perspective.height = height;
    } else {
      if (width > 0) options.camera.width = width;
      if (height > 0) options.camera.height = height;
      if (width > 0 && height == 0) options.camera.height = width / 2;
      if (height > 0 && width == 0) options.camera.width = 2 * height;
    }
    hdpv::sim::ApplyOverrides(sets, &options);
  } catch (const hdpv::InputError& e) {
    std::cerr << "hdpv_sim: " << e.what() << "\n";
    if (dynamic_cast<const hdpv::ConfigError*>(&e)) {
      std::cerr << "valid options (--set section.key=value):\n" << hdpv::core::WriteOptions(options);
    }
    return 2;
  }
  try {
    const hdpv::sim::RunStats s = hdpv::sim::RunSimulation(options, out, overwrite, !quiet);
    std::cerr << "hdpv_sim: wrote " << out << ": " << s.panoramas
              << (options.mode == "perspective" ? " views, " : " panoramas, ") << s.scans << " scans, route "
              << s.route_length_m << " m / " << s.duration_s << " s, in " << s.seconds << " s ("
              << s.panoramas / std::max(1e-9, s.seconds) << " frames/s)\n";
  } catch (const hdpv::InputError& e) {
    std::cerr << "hdpv_sim: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "hdpv_sim: internal error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
