#pragma once
// How far below the camera the road lies, from a frame's LiDAR returns.
//
// The road is the one flat surface a tilted multi-beam LiDAR hits at many
// distances around the vehicle, so among the returns a few metres away
// (beyond the vehicle, closer than most facades) the heights below the camera
// pile up at the road's. The estimate is the densest height bin there,
// refined by the mean of the returns within a bin of it. Used by
// mapping::BelowRoad (a point under the road is not a static one).
#include <optional>
#include <vector>

#include "hdpv/core/config.h"
#include "hdpv/depth/projection.h"

namespace hdpv::depth {

struct RoadOptions {
  double min_horizontal_m = 3.0;   // returns closer than this (horizontally) are the vehicle or its rack
  double max_horizontal_m = 20.0;  // farther ones are few per metre of road
  double min_below_m = 0.5;        // heights searched: this far below the camera ...
  double max_below_m = 6.0;        // ... to this far
  double bin_m = 0.05;             // histogram bin
  int min_returns = 100;           // returns in the densest bin +-1 to give an estimate

  template <class V>
  void VisitFields(V& v) {
    v.Field("min_horizontal_m", min_horizontal_m, "returns horizontally closer than this are ignored (m)");
    v.Field("max_horizontal_m", max_horizontal_m, "returns horizontally farther than this are ignored (m)");
    v.Field("min_below_m", min_below_m, "shallowest road depth below the camera searched (m)");
    v.Field("max_below_m", max_below_m, "deepest road depth below the camera searched (m)");
    v.Field("bin_m", bin_m, "height histogram bin (m)");
    v.Field("min_returns", min_returns, "returns near the densest height needed for an estimate");
  }
  void Check() const;
};

// Depth of the road below the camera centre (m, positive), along the camera
// frame's -z (the panorama is upright), or nullopt when too few returns lie
// in the searched band.
std::optional<double> RoadBelowCamera(const std::vector<ScanInput>& scans, const RoadOptions& options);

}  // namespace hdpv::depth
