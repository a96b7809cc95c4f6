#pragma once
// Writes one simulated sequence in the YUTO layout (../shared/yuto/README.md)
// plus ground truth that real YUTO lacks. See docs/simulator.md.
//
// <out>/Calibration/lidar.lcp, camera.ccp      copies of the real calibration
// <out>/PanoramicImages/<stem>.jpg             equirectangular panoramas
// <out>/LidarData/<round(GPSTime*1e9)>.bin     float32 x y z intensity, LiDAR frame
// <out>/GroundTruth_LBP_HQ_WGS_84_UTM___zone_17N_s.txt
// <out>/depth_gt/<stem>.png                    uint16 mm along the ray, 0 = sky
// <out>/groundtruth_tum.txt                    world_from_cam, first position subtracted
// <out>/groundtruth_lidar_tum.txt              world_from_lidar at each scan time, same origin
// <out>/sim_config.yaml                        the effective options
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "hdpv/geometry/rigid3.h"
#include "hdpv/sim/options.h"
#include "hdpv/sim/renderer.h"

namespace hdpv::sim {

struct RunStats {
  std::size_t panoramas = 0;   // or perspective views
  std::size_t scans = 0;
  double route_length_m = 0;
  double duration_s = 0;
  double seconds = 0;          // wall clock
};

// The data folder (core::DataDir: $HDPV_DATA_DIR, an installed share/hdpv, or the source tree's data/).
std::filesystem::path DataDir();

// The returns of one scan whose bearing in the camera frame lies inside the
// azimuth sector of `o` (lidar.sector_center_deg +- sector_width_deg / 2;
// all of them at 360 deg): the one-sided overlap of the real YUTO rig.
std::vector<LidarPoint> KeepSector(std::vector<LidarPoint> points, const geometry::Rigid3d& cam_from_lidar,
                                   const LidarOptions& o);

// Generates the sequence. The output is built in "<out>.tmp-<pid>" and renamed
// to out at the very end, so an interrupted run never leaves a complete-looking
// folder. InputError when out exists and overwrite is false, or an input file
// (calibration, textures) is missing.
RunStats RunSimulation(const SimOptions& options, const std::filesystem::path& out, bool overwrite,
                       bool show_progress);

}  // namespace hdpv::sim
