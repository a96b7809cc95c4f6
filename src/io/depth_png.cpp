// depth_gt/<stem>.png, our simulator's extension of the YUTO layout:
// 16-bit single channel, millimetres along the ray, 0 = no return.
#include <climits>
#include <cmath>
#include <cstdint>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "hdpv/core/error.h"
#include "hdpv/core/fs.h"
#include "hdpv/io/yuto_dataset.h"

namespace hdpv::io {
namespace fs = std::filesystem;

namespace {

// 16384 x 8192: twice the YUTO panorama each way. The 16-bit image and its
// float copy take 768 MB; a few-MB PNG of zeros could otherwise ask for 6 GB.
constexpr std::uint64_t kMaxDepthPixels = std::uint64_t{1} << 27;

std::uint32_t BigEndian32(const char* p) {
  const auto* u = reinterpret_cast<const unsigned char*>(p);
  return (std::uint32_t{u[0]} << 24) | (std::uint32_t{u[1]} << 16) | (std::uint32_t{u[2]} << 8) | u[3];
}

}  // namespace

cv::Mat ReadDepthPng(const fs::path& png) {
  if (!fs::is_regular_file(png)) throw InputError(png.string() + ": depth image not found");
  const std::string bytes = core::ReadTextFile(png);
  // cv::imread picks a decoder by content, so any format OpenCV links (DICOM,
  // JPEG 2000, EXR, ...) would parse the file; GDCM aborts the process on some
  // inputs (fuzz/corpus/depth_png/crash-gdcm-dicom-abort.png). Only PNG gets
  // decoded: the signature, then IHDR (always the first chunk) for the size.
  static constexpr char kSignature[8] = {'\x89', 'P', 'N', 'G', '\r', '\n', '\x1a', '\n'};
  if (bytes.size() < 24 || bytes.size() > static_cast<size_t>(INT_MAX) ||
      bytes.compare(0, 8, kSignature, 8) != 0 || bytes.compare(12, 4, "IHDR") != 0)
    throw InputError(png.string() + ": not a PNG file (depth PNG expected)");
  const std::uint64_t width = BigEndian32(&bytes[16]), height = BigEndian32(&bytes[20]);
  if (width * height > kMaxDepthPixels)
    throw InputError(png.string() + ": depth PNG of " + std::to_string(width) + " x " +
                     std::to_string(height) + " pixels is larger than " + std::to_string(kMaxDepthPixels));
  const cv::Mat mm =
      cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8U, const_cast<char*>(bytes.data())),
                   cv::IMREAD_UNCHANGED);
  if (mm.empty()) throw InputError(png.string() + ": cannot read or decode depth PNG");
  if (mm.type() != CV_16UC1)
    throw InputError(png.string() + ": depth PNG must be 16-bit single channel (millimetres)");
  // A true division (OpenCV scales by the rounded reciprocal): 7000 mm reads back as exactly 7 m.
  cv::Mat m(mm.size(), CV_32F);
  for (int r = 0; r < mm.rows; ++r) {
    const std::uint16_t* in = mm.ptr<std::uint16_t>(r);
    float* out = m.ptr<float>(r);
    for (int c = 0; c < mm.cols; ++c) out[c] = static_cast<float>(in[c]) / 1000.0f;
  }
  return m;
}

void WriteDepthPng(const fs::path& png, const cv::Mat& depth_m) {
  HDPV_CHECK(!depth_m.empty() && depth_m.channels() == 1 &&
                 (depth_m.depth() == CV_32F || depth_m.depth() == CV_64F),
             "WriteDepthPng wants a one-channel CV_32F/CV_64F image, got type " << depth_m.type());
  cv::Mat d;
  depth_m.convertTo(d, CV_64F);
  cv::Mat mm(d.size(), CV_16UC1);
  for (int r = 0; r < d.rows; ++r) {
    const double* in = d.ptr<double>(r);
    std::uint16_t* out = mm.ptr<std::uint16_t>(r);
    for (int c = 0; c < d.cols; ++c) {
      const double v = std::round(in[c] * 1000.0);
      // Beyond the 16-bit range a clamped value would be a wrong depth; 0 says "none".
      out[c] = (std::isfinite(v) && v > 0 && v <= 65535.0) ? static_cast<std::uint16_t>(v) : 0;
    }
  }
  std::vector<uchar> buf;
  if (!cv::imencode(".png", mm, buf)) throw InputError(png.string() + ": PNG encoding failed");
  core::WriteFileAtomically(png, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size()));
  });
}

}  // namespace hdpv::io
