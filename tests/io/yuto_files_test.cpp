// Ground truth, LiDAR scans, depth PNGs and the hdpv_project CLI.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>

#include "hdpv/core/error.h"
#include "hdpv/io/yuto_dataset.h"
#include "io_test_util.h"

namespace hdpv::io {
namespace {
namespace fs = std::filesystem;

using testing::ExpectInputError;
using testing::kCalib;
using testing::TempDir;


std::string Records(const std::vector<std::array<float, 4>>& r) {
  std::string s(r.size() * 16, '\0');
  std::memcpy(s.data(), r.data(), s.size());
  return s;
}

const char* kHeader =
    "ImNum Cam CamImNm Rotate Error GPSTime Index Filename East North Height Omega Phi Kappa img_h img_w\n";

TEST(GroundTruth, ParsesRowsAndStripsTif) {
  TempDir t;
  const fs::path f = t.Write(
      "gt.txt", std::string(kHeader) +
                    "1 0 1 0 0.01 345678.125 1 LB_0001.tif 630001.5 4850002.25 180.75 1.5 -2.5 93.25 4000 8000\r\n"
                    "\n"
                    "2 0 2 0 0.01 345678.925 2 LB_0002.tif 630002.5 4850003.25 181.75 1 2 3 4000 8000\n");
  const std::vector<GroundTruthRow> rows = ReadGroundTruth(f);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].im_num, 1);
  EXPECT_EQ(rows[0].gps_time_s, 345678.125);
  EXPECT_EQ(rows[0].stem, "LB_0001");
  EXPECT_EQ(rows[0].east_north_height, Eigen::Vector3d(630001.5, 4850002.25, 180.75));
  EXPECT_EQ(rows[0].omega_deg, 1.5);
  EXPECT_EQ(rows[0].phi_deg, -2.5);
  EXPECT_EQ(rows[0].kappa_deg, 93.25);
  EXPECT_EQ(rows[0].img_h, 4000);
  EXPECT_EQ(rows[0].img_w, 8000);
  EXPECT_EQ(rows[1].stem, "LB_0002");

  // Write -> read keeps every value (17 digits).
  std::vector<GroundTruthRow> w = rows;
  w[1].gps_time_s = 1234567890.123456789;
  w[1].east_north_height.x() = 630002.123456789;
  const fs::path g = t.path / "gt2.txt";
  WriteGroundTruth(g, w);
  const std::vector<GroundTruthRow> back = ReadGroundTruth(g);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].gps_time_s, w[1].gps_time_s);
  EXPECT_EQ(back[1].east_north_height, w[1].east_north_height);
  EXPECT_EQ(back[1].stem, "LB_0002");
}

TEST(GroundTruth, BadRowsNameFileAndLine) {
  TempDir t;
  const fs::path cols = t.Write(
      "a.txt", std::string(kHeader) +
                   "1 0 1 0 0 10.0 1 a.tif 1 2 3 4 5 6 4000 8000\n"
                   "2 0 2 0 0 11.0 2 b.tif 1 2 3 4 5 6 4000\n");
  std::string msg = ExpectInputError([&] { ReadGroundTruth(cols); });
  EXPECT_CONTAINS(msg, cols.string() + ":3:");
  EXPECT_CONTAINS(msg, "16 columns, found 15");

  const fs::path num = t.Write("b.txt", std::string(kHeader) + "1 0 1 0 0 10.0 1 a.tif 1 2 3 4 5,5 6 4000 8000\n");
  msg = ExpectInputError([&] { ReadGroundTruth(num); });
  EXPECT_CONTAINS(msg, num.string() + ":2:");
  EXPECT_CONTAINS(msg, "Phi");
  EXPECT_CONTAINS(msg, "5,5");

  const fs::path empty = t.Write("c.txt", kHeader);
  EXPECT_CONTAINS(ExpectInputError([&] { ReadGroundTruth(empty); }), "no ground-truth rows");
  EXPECT_CONTAINS(ExpectInputError([&] { ReadGroundTruth(t.path / "none.txt"); }), "none.txt");
}

// With a list to fill (dataset.on_bad_frame: skip), a bad row is named there
// by file and line and left out; the good rows are read as before.
TEST(GroundTruth, BadRowsAreListedWhenSkipping) {
  TempDir t;
  const fs::path f = t.Write("d.txt", std::string(kHeader) +
                                          "1 0 1 0 0 10.0 1 a.tif 1 2 3 4 5 6 4000 8000\n"
                                          "2 0 2 0 0 11.0 2 b.tif 1 2 x 4 5 6 4000 8000\n"
                                          "3 0 3 0 0 12.0 3 c.tif 1 2 3 4 5 6 4000 8000\n");
  std::vector<SkippedInput> skipped;
  const std::vector<GroundTruthRow> rows = ReadGroundTruth(f, &skipped);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].stem, "c");
  ASSERT_EQ(skipped.size(), 1u);
  EXPECT_EQ(skipped[0].item, f.string() + ":3");
  EXPECT_CONTAINS(skipped[0].reason, "column 11 (Height) is not a number: 'x'");
  EXPECT_CONTAINS(ExpectInputError([&] { ReadGroundTruth(f); }), f.string() + ":3:");
}

TEST(LidarScan, ReadsRecordsAndDropsNonFinite) {
  TempDir t;
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const fs::path f = t.Write("1700000000123456789.bin",
                             Records({{1, 2, 3, 4}, {nan, 0, 0, 1}, {5, 6, 7, 8}, {0, inf, 0, 1}, {0, 0, 0, nan}}));
  const LidarScan s = ReadLidarScan(f);
  EXPECT_EQ(s.timestamp_ns, 1700000000123456789);
  EXPECT_EQ(s.dropped_non_finite, 3u);
  ASSERT_EQ(s.points->size(), 2u);
  EXPECT_EQ(s.points->width, 2u);
  EXPECT_EQ(s.points->height, 1u);
  EXPECT_TRUE(s.points->is_dense);
  EXPECT_EQ((*s.points)[1].x, 5);
  EXPECT_EQ((*s.points)[1].intensity, 8);
  EXPECT_EQ(ReadLidarRecords(f).size(), 5u);

  EXPECT_EQ(ScanTimestampFromName("123.bin"), std::optional<std::int64_t>(123));
  EXPECT_FALSE(ScanTimestampFromName("12a.bin"));
  EXPECT_FALSE(ScanTimestampFromName("-12.bin"));
  EXPECT_FALSE(ScanTimestampFromName("99999999999999999999.bin"));  // overflows int64
  EXPECT_EQ(ReadLidarScan(t.Write("scan.bin", "")).points->size(), 0u);

  const fs::path bad = t.Write("7.bin", std::string(33, '\0'));
  const std::string msg = ExpectInputError([&] { ReadLidarScan(bad); });
  EXPECT_CONTAINS(msg, bad.string());
  EXPECT_CONTAINS(msg, "33");
  EXPECT_CONTAINS(ExpectInputError([&] { ReadLidarScan(t.path / "8.bin"); }), "8.bin");

  // Write -> read is exact.
  Cloud c;
  for (int i = 0; i < 10; ++i) {
    pcl::PointXYZI p;
    p.x = 0.1f * i;
    p.y = -1.7f * i;
    p.z = 3.3f;
    p.intensity = float(i);
    c.push_back(p);
  }
  WriteLidarScan(t.path / "9.bin", c);
  const LidarScan r = ReadLidarScan(t.path / "9.bin");
  ASSERT_EQ(r.points->size(), 10u);
  for (int i = 0; i < 10; ++i) EXPECT_EQ((*r.points)[i].y, c[i].y);
}

TEST(DepthPng, RoundTripInMillimetres) {
  TempDir t;
  cv::Mat d(4, 5, CV_32F, cv::Scalar(0));
  d.at<float>(0, 0) = 1.2344f;   // -> 1234 mm
  d.at<float>(0, 1) = 65.535f;   // largest representable
  d.at<float>(0, 2) = 65.6f;     // too far: no return
  d.at<float>(0, 3) = -1.0f;     // invalid: no return
  d.at<float>(0, 4) = std::numeric_limits<float>::quiet_NaN();
  d.at<float>(1, 0) = 0.0004f;   // rounds to 0 mm = none
  d.at<float>(2, 2) = 7.0f;
  const fs::path p = t.path / "d.png";
  WriteDepthPng(p, d);
  const cv::Mat raw = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(raw.type(), CV_16UC1);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 0), 1234);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 1), 65535);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 2), 0);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 3), 0);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 4), 0);
  EXPECT_EQ(raw.at<std::uint16_t>(1, 0), 0);
  const cv::Mat m = ReadDepthPng(p);
  ASSERT_EQ(m.type(), CV_32F);
  EXPECT_NEAR(m.at<float>(0, 0), 1.234, 1e-6);
  EXPECT_NEAR(m.at<float>(0, 1), 65.535, 1e-5);
  EXPECT_EQ(m.at<float>(2, 2), 7.0f);
  EXPECT_EQ(cv::countNonZero(m), 3);

  cv::imwrite((t.path / "rgb.png").string(), cv::Mat(3, 3, CV_8UC3, cv::Scalar(1, 2, 3)));
  EXPECT_CONTAINS(ExpectInputError([&] { ReadDepthPng(t.path / "rgb.png"); }), "16-bit");
  EXPECT_CONTAINS(ExpectInputError([&] { ReadDepthPng(t.Write("x.png", "junk")); }), "x.png");
}

std::uint32_t Crc32(const std::string& bytes) {  // the PNG (zlib) CRC
  std::uint32_t c = 0xffffffffu;
  for (unsigned char b : bytes) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return c ^ 0xffffffffu;
}

// The IHDR of a 16-bit grey PNG, then IEND: a valid header, no pixels.
std::string Png16(std::uint32_t width, std::uint32_t height) {
  auto be32 = [](std::uint32_t v) {
    return std::string{static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8),
                       static_cast<char>(v)};
  };
  auto chunk = [&](const std::string& type, const std::string& body) {
    const std::string tb = type + body;
    return be32(static_cast<std::uint32_t>(body.size())) + tb + be32(Crc32(tb));
  };
  const std::string ihdr = be32(width) + be32(height) + std::string("\x10\x00\x00\x00\x00", 5);
  return std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", ihdr) + chunk("IEND", "");
}

// Found by fuzz/depth_png_fuzz: cv::imread decoded the file with whichever
// codec recognised it, and GDCM (DICOM) aborted the process on a file with
// "DICM" at byte 128 (fuzz/corpus/depth_png/crash-gdcm-dicom-abort.png). Only
// PNG is decoded now, and only up to 2^27 pixels (a small PNG of zeros could
// ask for gigabytes).
TEST(YutoFiles, DepthPngDecodesOnlyPngOfABoundedSize) {
  TempDir t("depth_png_only");
  const fs::path gdcm = fs::path(HDPV_SOURCE_DIR) / "fuzz/corpus/depth_png/crash-gdcm-dicom-abort.png";
  EXPECT_CONTAINS(ExpectInputError([&] { ReadDepthPng(gdcm); }), "not a PNG file");
  cv::imwrite((t.path / "d.tiff").string(), cv::Mat(3, 3, CV_16UC1, cv::Scalar(1000)));
  EXPECT_CONTAINS(ExpectInputError([&] { ReadDepthPng(t.path / "d.tiff"); }), "not a PNG file");
  EXPECT_CONTAINS(ExpectInputError([&] { ReadDepthPng(t.Write("huge.png", Png16(20000, 20000))); }),
                  "depth PNG of 20000 x 20000 pixels is larger than 134217728");
  // The header alone is not a decodable image.
  EXPECT_CONTAINS(ExpectInputError([&] { ReadDepthPng(t.Write("small.png", Png16(4, 3))); }), "cannot read");
}

// --- hdpv_project --------------------------------------------------------

int RunTool(const std::string& cmd) {
  const int status = std::system((cmd + " 2>/dev/null").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}
const std::string kTool = std::string(HDPV_BIN_DIR) + "/hdpv_project";

std::vector<std::vector<std::string>> ReadCsv(const fs::path& p) {
  std::ifstream in(p);
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}

TEST(HdpvProject, OneRowPerPointInInputOrder) {
  TempDir t;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // Hand values (param_a, 8000 x 4000) from the independent transcription in
  // yuto_calibration_test.cpp.
  const fs::path scan = t.Write("s.bin", Records({{5, 1, 2, 1}, {-3, 4, -1.5, 2}, {nan, 0, 0, 3}, {10, -2, -6, 4}}));
  const fs::path out = t.path / "o.csv";
  const std::string base = kTool + " --lcp '" + (kCalib / "param_a/lidar.lcp").string() + "' --ccp '" +
                           (kCalib / "param_a/camera.ccp").string() + "' --width 8000 --height 4000";
  ASSERT_EQ(RunTool(base + " --scan '" + scan.string() + "' --out '" + out.string() + "'"), 0);
  const auto rows = ReadCsv(out);
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[0], std::vector<std::string>({"index", "u", "v", "range_m"}));
  const double hand[3][3] = {{1513.883936981, 1798.551029511, 5.632687901142},
                             {6713.689161301, 3010.784591904, 4.953668789660},
                             {2666.324082712, 2302.475920678, 11.851650375871}};
  const int row_of[3] = {1, 2, 4};
  for (int k = 0; k < 3; ++k) {
    const auto& r = rows[row_of[k]];
    ASSERT_EQ(r.size(), 4u);
    EXPECT_EQ(std::stoi(r[0]), row_of[k] - 1);
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(std::stod(r[j + 1]), hand[k][j], 1e-6);
  }
  EXPECT_EQ(rows[3], std::vector<std::string>({"2", "nan", "nan", "nan"}));

  // Bad input: exit 2, no (partial) output.
  const fs::path bad = t.Write("b.bin", std::string(20, '\0'));
  const fs::path out2 = t.path / "o2.csv";
  EXPECT_EQ(RunTool(base + " --scan '" + bad.string() + "' --out '" + out2.string() + "'"), 2);
  EXPECT_FALSE(fs::exists(out2));
  const fs::path xml = t.Write("bad.lcp", "<a><b>");
  EXPECT_EQ(RunTool(kTool + " --lcp '" + xml.string() + "' --ccp '" + (kCalib / "param_a/camera.ccp").string() +
                "' --width 8 --height 4 --scan '" + scan.string() + "' --out '" + out2.string() + "'"),
            2);
  EXPECT_FALSE(fs::exists(out2));
  EXPECT_EQ(RunTool(base + " --scan '" + scan.string() + "'"), 2);  // --out missing
  EXPECT_EQ(RunTool(kTool + " --help >/dev/null"), 0);
}

TEST(HdpvProject, LibraryProjectionMatchesCameraChain) {
  const YutoCalibration c = LoadYutoCalibration(kCalib / "param_b/lidar.lcp", kCalib / "param_b/camera.ccp");
  const auto p = ProjectRecords({{0.5f, -7, 3, 0}, {0, 0, 0, std::numeric_limits<float>::infinity()}}, c, 8000, 4000);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_TRUE(p[0].valid);
  EXPECT_NEAR(p[0].u, 3780.001299376, 1e-6);
  EXPECT_NEAR(p[0].v, 472.699233275, 1e-6);
  EXPECT_NEAR(p[0].range_m, 7.902455183896, 1e-9);
  EXPECT_FALSE(p[1].valid);
  EXPECT_TRUE(std::isnan(p[1].u));
}

}  // namespace
}  // namespace hdpv::io
