#include "hdpv/features/feature_extractor.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "hdpv/features/matcher.h"
#include "synthetic_image.h"

namespace hdpv::features {
namespace {

using testing::TexturedImage;

FeatureExtractorOptions SmallOptions() {
  FeatureExtractorOptions o;
  o.n_features = 800;
  o.grid_cols = 16;
  o.grid_rows = 8;
  return o;
}

TEST(FeatureExtractor, CountSpreadAndBearings) {
  const cv::Mat img = TexturedImage(512, 256, 1);
  const FeatureExtractor fx(SmallOptions());
  const FrameFeatures f = fx.Extract(img);
  ASSERT_EQ(f.size(), 800u);
  ASSERT_EQ(f.descriptors.rows, 800);
  ASSERT_EQ(f.descriptors.cols, 32);
  ASSERT_EQ(f.descriptors.type(), CV_8U);
  ASSERT_EQ(f.uv.size(), 800u);
  ASSERT_EQ(f.bearings.size(), 800u);
  // Grid spread: usable rows are 10%..80% of the height = cell rows 1..6 (partly 0 and 6).
  std::vector<int> per_cell(16 * 8, 0);
  for (size_t i = 0; i < f.size(); ++i) {
    const auto& kp = f.keypoints[i];
    EXPECT_DOUBLE_EQ(f.uv[i].x(), kp.pt.x + 0.5);
    EXPECT_DOUBLE_EQ(f.uv[i].y(), kp.pt.y + 0.5);
    EXPECT_GE(f.uv[i].x(), 0.0);
    EXPECT_LT(f.uv[i].x(), 512.0);
    const Eigen::Vector3d b = f.camera.Unproject(f.uv[i]);
    EXPECT_LT((f.bearings[i] - b).norm(), 1e-12);
    EXPECT_NEAR(f.bearings[i].norm(), 1.0, 1e-12);
    ++per_cell[static_cast<size_t>(std::min(7, static_cast<int>(f.uv[i].y() / 32)) * 16 +
                                   std::min(15, static_cast<int>(f.uv[i].x() / 32)))];
  }
  int occupied = 0, max_count = 0;
  for (int cy = 1; cy <= 5; ++cy)  // fully usable cell rows
    for (int cx = 0; cx < 16; ++cx) {
      const int c = per_cell[static_cast<size_t>(cy * 16 + cx)];
      occupied += c > 0;
      max_count = std::max(max_count, c);
    }
  EXPECT_EQ(occupied, 5 * 16);
  // 800 over 16 x ~5.6 usable cell rows is ~9 per cell; spreading keeps cells near that.
  EXPECT_LE(max_count, 12);
  EXPECT_EQ(f.level_scale.size(), 8u);
  EXPECT_FLOAT_EQ(f.level_scale[1], 1.2f);
}

TEST(FeatureExtractor, MasksAreRespected) {
  const cv::Mat img = TexturedImage(512, 256, 2);
  auto opt = SmallOptions();
  opt.mask_top_fraction = 0.25;
  opt.mask_bottom_fraction = 0.25;
  // A mask PNG removing the left half.
  const auto png = std::filesystem::temp_directory_path() / "hdpv_features_test_mask.png";
  cv::Mat m(128, 256, CV_8U, cv::Scalar(255));  // another size on purpose: it gets resized
  m.colRange(0, 128).setTo(0);
  ASSERT_TRUE(cv::imwrite(png.string(), m));
  opt.mask_path = png.string();
  const FrameFeatures f = FeatureExtractor(opt).Extract(img);
  std::filesystem::remove(png);
  ASSERT_GT(f.size(), 300u);
  for (const auto& uv : f.uv) {
    EXPECT_GE(uv.y(), 64.0);
    EXPECT_LT(uv.y(), 192.0);
    EXPECT_GE(uv.x(), 256.0);
  }
}

TEST(FeatureExtractor, MissingMaskPngIsAnInputErrorNamingIt) {
  auto opt = SmallOptions();
  opt.mask_path = "/nonexistent/mask.png";
  try {
    FeatureExtractor fx(opt);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/mask.png"), std::string::npos);
  }
}

TEST(FeatureExtractor, Deterministic) {
  const cv::Mat img = TexturedImage(512, 256, 3);
  const FeatureExtractor fx(SmallOptions());
  const FrameFeatures a = fx.Extract(img), b = fx.Extract(img);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.keypoints[i].pt, b.keypoints[i].pt);
    EXPECT_EQ(a.keypoints[i].octave, b.keypoints[i].octave);
    EXPECT_EQ(a.keypoints[i].angle, b.keypoints[i].angle);
  }
  EXPECT_EQ(cv::norm(a.descriptors, b.descriptors, cv::NORM_HAMMING), 0.0);
}

TEST(FeatureExtractor, SeamIsCoveredOnlyWithWrap) {
  const cv::Mat img = TexturedImage(512, 256, 4);
  auto opt = SmallOptions();
  auto near_seam = [](const FrameFeatures& f) {
    int n = 0;
    for (const auto& uv : f.uv) n += (uv.x() < 12 || uv.x() > 500);
    return n;
  };
  const FrameFeatures wrapped = FeatureExtractor(opt).Extract(img);
  opt.wrap_seam = false;
  const FrameFeatures plain = FeatureExtractor(opt).Extract(img);
  EXPECT_GT(near_seam(wrapped), 10);
  EXPECT_EQ(near_seam(plain), 0);  // ORB keeps 31 px off the border
}

TEST(FeatureExtractor, SeamCornersAreDescribedFromTheWrappedImage) {
  // Shifting the panorama by half its width (a whole number of grid cells)
  // moves seam corners to the middle; at level 0 the shifted image is the
  // same pixels, so the same corner must get the same angle and descriptor.
  const cv::Mat img = TexturedImage(512, 256, 6);
  const FeatureExtractor fx(SmallOptions());
  const FrameFeatures a = fx.Extract(img), b = fx.Extract(testing::ShiftColumns(img, 256));
  int seam = 0, found = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a.keypoints[i].octave != 0 || (a.uv[i].x() > 20 && a.uv[i].x() < 492)) continue;
    ++seam;
    const float x = std::fmod(a.keypoints[i].pt.x + 256.f, 512.f);
    for (size_t j = 0; j < b.size(); ++j) {
      if (b.keypoints[j].octave != 0 || b.keypoints[j].pt.x != x || b.keypoints[j].pt.y != a.keypoints[i].pt.y)
        continue;
      ++found;
      EXPECT_EQ(b.keypoints[j].angle, a.keypoints[i].angle);
      EXPECT_EQ(HammingDistance(a.descriptors, static_cast<int>(i), b.descriptors, static_cast<int>(j)), 0);
    }
  }
  EXPECT_GE(seam, 5);
  EXPECT_GE(found, seam * 8 / 10);
}

TEST(FeatureExtractor, KeypointsOfEveryLevelAreWhereTheirCornersAre) {
  // A bright square centred on the image: the image and every pyramid level
  // (cv::resize aligns pixel centres) are symmetric under a half turn about
  // the centre, so the corners found at a level average to the centre. A
  // level pixel mapped to level 0 as x * scale (instead of its centre) is off
  // by 0.5 (scale - 1) px: 0.36 px at level 3, 1.3 px at level 7.
  cv::Mat img(512, 1024, CV_8U, cv::Scalar(40));
  img(cv::Rect(432, 176, 160, 160)).setTo(220);
  const double cx = 511.5, cy = 255.5;  // OpenCV image coordinates of the centre
  FeatureExtractorOptions o;
  o.mask_top_fraction = 0;
  o.mask_bottom_fraction = 0;
  const FrameFeatures f = FeatureExtractor(o).Extract(img);
  std::vector<Eigen::Vector2d> sum(8, Eigen::Vector2d::Zero());
  std::vector<int> n(8, 0);
  for (const auto& kp : f.keypoints) {
    ASSERT_LT(std::abs(std::abs(kp.pt.x - cx) - 80), 3 * std::pow(1.2, kp.octave)) << kp.pt.x << " octave " << kp.octave;
    sum[kp.octave] += Eigen::Vector2d(kp.pt.x, kp.pt.y);
    ++n[kp.octave];
  }
  int levels = 0;
  for (int l = 0; l < 8; ++l) {
    if (n[l] < 4) continue;
    ++levels;
    const Eigen::Vector2d mean = sum[l] / n[l];
    EXPECT_NEAR(mean.x(), cx, 0.1 * std::pow(1.2, l)) << "level " << l << " (" << n[l] << " corners)";
    EXPECT_NEAR(mean.y(), cy, 0.1 * std::pow(1.2, l)) << "level " << l << " (" << n[l] << " corners)";
  }
  EXPECT_GE(levels, 6);
}

TEST(FeatureExtractor, ParallelAndSerialAgree) {
  cv::Mat img = TexturedImage(512, 256, 7);
  img.colRange(256, 512).convertTo(img.colRange(256, 512), -1, 0.125, 100);  // weak cells too
  auto opt = SmallOptions();
  const FrameFeatures a = FeatureExtractor(opt).Extract(img);
  opt.parallel = false;
  const FrameFeatures b = FeatureExtractor(opt).Extract(img);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.keypoints[i].pt, b.keypoints[i].pt);
    EXPECT_EQ(a.keypoints[i].octave, b.keypoints[i].octave);
    EXPECT_EQ(a.keypoints[i].response, b.keypoints[i].response);
  }
  EXPECT_EQ(cv::norm(a.descriptors, b.descriptors, cv::NORM_HAMMING), 0.0);
}

TEST(FeatureExtractor, LowContrastCellsGetTheSecondPass) {
  // Left half at full contrast, right half at 1/8: the first pass (threshold
  // 20) finds little on the right, the second (7) fills it.
  cv::Mat img = TexturedImage(512, 256, 5);
  cv::Mat right = img.colRange(256, 512);
  right.convertTo(right, -1, 0.125, 100);
  auto opt = SmallOptions();
  const FrameFeatures f = FeatureExtractor(opt).Extract(img);
  int on_right = 0;
  for (const auto& uv : f.uv) on_right += uv.x() >= 280 && uv.x() < 490;
  opt.min_fast_threshold = opt.fast_threshold;  // no second pass
  const FrameFeatures g = FeatureExtractor(opt).Extract(img);
  int on_right_g = 0;
  for (const auto& uv : g.uv) on_right_g += uv.x() >= 280 && uv.x() < 490;
  EXPECT_GT(on_right, 2 * on_right_g + 50);
}

TEST(FeatureExtractorOptions, CheckRejectsBadValues) {
  FeatureExtractorOptions o;
  EXPECT_NO_THROW(o.Check());
  o.min_fast_threshold = 30;
  EXPECT_THROW(o.Check(), core::OptionError);
  o = FeatureExtractorOptions();
  o.mask_top_fraction = 0.6;
  o.mask_bottom_fraction = 0.5;
  EXPECT_THROW(o.Check(), core::OptionError);
}

}  // namespace
}  // namespace hdpv::features
