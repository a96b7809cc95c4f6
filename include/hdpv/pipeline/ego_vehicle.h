#pragma once
// The ego-vehicle mask of a sequence, found before tracking starts
// (features/ego_mask.h) from frames spread evenly over the whole sequence.
#include <opencv2/core.hpp>
#include <string>

#include "hdpv/features/ego_mask.h"
#include "hdpv/io/yuto_dataset.h"

namespace hdpv::pipeline {

struct EgoVehicle {
  features::EgoMask mask;  // vehicle = 255
  cv::Mat overlay;         // BGR: a frame with the vehicle shaded, for the report
  double seconds = 0;
};

// Reads options.frames panoramas evenly spread over the whole recording of
// `dataset` (its frame selection is ignored; unreadable panoramas are passed
// over); InputError when fewer than 4 could be read.
EgoVehicle FindEgoVehicle(const io::DatasetOptions& dataset, const features::EgoMaskOptions& options);

// JPEG bytes (quality 85) of an image scaled to at most max_width,
// base64-encoded, for a data: URL in the report.
std::string JpegBase64(const cv::Mat& image, int max_width = 1024);

}  // namespace hdpv::pipeline
