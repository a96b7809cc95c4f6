#include "hdpv/io/yuto_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "hdpv/core/error.h"
#include "hdpv/geometry/equirect_camera.h"
#include "io_test_util.h"

namespace hdpv::io {
namespace {
namespace fs = std::filesystem;

using testing::ExpectInputError;
using testing::kCalib;
using testing::TempDir;

YutoCalibration LoadSet(const std::string& set) {
  return LoadYutoCalibration(kCalib / set / "lidar.lcp", kCalib / set / "camera.ccp");
}

// ---------------------------------------------------------------------------
// The reference script transcribed independently of the library: explicit
// sin/cos matrices, row vectors, the 4x3 blocks [R; t] * M as MATLAB builds them.
using Mat = Eigen::Matrix3d;
Mat Rx(double d) {
  const double a = d * M_PI / 180, c = std::cos(a), s = std::sin(a);
  Mat m;
  m << 1, 0, 0, 0, c, -s, 0, s, c;
  return m;
}
Mat Ry(double d) {
  const double a = d * M_PI / 180, c = std::cos(a), s = std::sin(a);
  Mat m;
  m << c, 0, s, 0, 1, 0, -s, 0, c;
  return m;
}
Mat Rz(double d) {
  const double a = d * M_PI / 180, c = std::cos(a), s = std::sin(a);
  Mat m;
  m << c, -s, 0, s, c, 0, 0, 0, 1;
  return m;
}
Mat rotxyz(double r, double p, double h) { return Rz(h) * Ry(p) * Rx(r); }

struct ScriptResult {
  double u, v, range;
};
ScriptResult Script(const double l[6], const double c[6], const Eigen::Vector3d& xs, int W, int H) {
  Eigen::Matrix<double, 4, 3> Tv2i;
  Tv2i.topRows<3>() = rotxyz(l[0], l[1], l[2]);
  Tv2i.row(3) << l[3], l[4], l[5];
  Tv2i = Tv2i * rotxyz(0, 0, -90);
  Eigen::Matrix<double, 4, 3> Tc2i;
  Tc2i.topRows<3>() = rotxyz(c[0], c[1], c[2]);
  Tc2i.row(3) << c[3], c[4], c[5];
  Tc2i = Tc2i * rotxyz(180, 0, 0);
  const Eigen::Vector3d x_imu = Tv2i.topRows<3>() * xs + Tv2i.row(3).transpose();
  const Eigen::Vector3d x = Tc2i.topRows<3>().transpose() * (x_imu - Tc2i.row(3).transpose());
  const double theta = std::atan2(x.y(), x.x()) * 180 / M_PI + 180;
  const double phi = std::atan2(std::sqrt(x.x() * x.x() + x.y() * x.y()), x.z()) * 180 / M_PI;
  return {W - theta / 360 * W, phi / 180 * H, x.norm()};
}

// Values as written in the files (the test reads them itself, below, from the text).
const double kLidarA[6] = {-179.589305, -44.644867, -0.613527, 0.1228, 0.0068, -0.1814};
const double kCamA[6] = {0.9748, -0.1090, 178.9062, -0.03, -0.0088, -0.103};
const double kLidarB[6] = {178.869094016, -44.844306361, 1.933645172, 0.111744, 0.010389, -0.181398};
const double kCamB[6] = {0.15, -0.05, -179.65, -0.031239, 0.0, -0.1115382};

void ExpectParsed(const YutoCalibration& c, const double l[6], const double cam[6]) {
  EXPECT_EQ(c.lidar.imu_ex_deg, l[0]);
  EXPECT_EQ(c.lidar.imu_ey_deg, l[1]);
  EXPECT_EQ(c.lidar.imu_ez_deg, l[2]);
  EXPECT_EQ(c.lidar.lever_arm_m, Eigen::Vector3d(l[3], l[4], l[5]));
  EXPECT_EQ(c.camera.ex_deg, cam[0]);
  EXPECT_EQ(c.camera.ey_deg, cam[1]);
  EXPECT_EQ(c.camera.ez_deg, cam[2]);
  EXPECT_EQ(c.camera.lever_arm_m, Eigen::Vector3d(cam[3], cam[4], cam[5]));
}

TEST(YutoCalibration, ParsesBothRealSets) {
  const YutoCalibration a = LoadSet("param_a");
  ExpectParsed(a, kLidarA, kCamA);
  const YutoCalibration b = LoadSet("param_b");
  ExpectParsed(b, kLidarB, kCamB);
  EXPECT_EQ(b.lcp_path, kCalib / "param_b" / "lidar.lcp");
}

// data/calib is a copy of ../shared/yuto/calib; the parse must agree on both.
TEST(YutoCalibration, SharedCopyParsesTheSame) {
  const fs::path shared = fs::path(HDPV_SHARED_DIR) / "yuto" / "calib";
  if (!fs::is_directory(shared)) GTEST_SKIP() << shared << " absent";
  for (const char* set : {"param_a", "param_b"}) {
    const YutoCalibration a = LoadSet(set);
    const YutoCalibration b = LoadYutoCalibration(shared / set / "lidar.lcp", shared / set / "camera.ccp");
    EXPECT_EQ(a.cam_from_lidar().ToMatrix(), b.cam_from_lidar().ToMatrix()) << set;
  }
}

// Pixels from a plain-Python transcription of the MATLAB script (double
// precision, written out by hand, independent of this code base), W x H = 8000 x 4000.
struct HandPixel {
  char set;
  double x, y, z, u, v, range;
};
const HandPixel kHand[] = {
    {'a', 5.0, 1.0, 2.0, 1513.883936981, 1798.551029511, 5.632687901142},
    {'a', -3.0, 4.0, -1.5, 6713.689161301, 3010.784591904, 4.953668789660},
    {'a', 0.5, -7.0, 3.0, 3677.329903694, 485.410395331, 7.896055929532},
    {'a', 10.0, -2.0, -6.0, 2666.324082712, 2302.475920678, 11.851650375871},
    {'b', 5.0, 1.0, 2.0, 1511.198481419, 1759.044568929, 5.636109240036},
    {'b', -3.0, 4.0, -1.5, 6735.286189512, 3047.915402254, 4.947210474325},
    {'b', 0.5, -7.0, 3.0, 3780.001299376, 472.699233275, 7.902455183896},
    {'b', 10.0, -2.0, -6.0, 2662.464451881, 2263.051706804, 11.852820401167},
};

TEST(YutoCalibration, ReproducesHandComputedReferencePixels) {
  const YutoCalibration a = LoadSet("param_a"), b = LoadSet("param_b");
  for (const HandPixel& h : kHand) {
    const YutoCalibration& c = h.set == 'a' ? a : b;
    const Eigen::Vector3d p_in_cam = c.cam_from_lidar() * Eigen::Vector3d(h.x, h.y, h.z);
    Eigen::Vector2d uv;
    ASSERT_TRUE(ReferenceProject(p_in_cam, 8000, 4000, &uv));
    EXPECT_NEAR(uv.x(), h.u, 1e-6) << h.set << " " << h.x;
    EXPECT_NEAR(uv.y(), h.v, 1e-6) << h.set << " " << h.x;
    EXPECT_NEAR(p_in_cam.norm(), h.range, 1e-9);
    // Another resolution scales the pixels, nothing else.
    ASSERT_TRUE(ReferenceProject(p_in_cam, 2000, 1000, &uv));
    EXPECT_NEAR(uv.x(), h.u / 4, 1e-6);
    EXPECT_NEAR(uv.y(), h.v / 4, 1e-6);
  }
}

TEST(YutoCalibration, MatchesScriptTranscriptionOnRandomPoints) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> d(-40, 40);
  for (const char* set : {"param_a", "param_b"}) {
    const YutoCalibration c = LoadSet(set);
    const double* l = std::string(set) == "param_a" ? kLidarA : kLidarB;
    const double* k = std::string(set) == "param_a" ? kCamA : kCamB;
    const geometry::EquirectCamera cam(2000, 1000);
    for (int i = 0; i < 500; ++i) {
      const Eigen::Vector3d xs(d(rng), d(rng), d(rng));
      const ScriptResult s = Script(l, k, xs, 2000, 1000);
      const Eigen::Vector3d p = c.cam_from_lidar() * xs;
      Eigen::Vector2d uv;
      ASSERT_TRUE(ReferenceProject(p, 2000, 1000, &uv));
      EXPECT_NEAR(uv.x(), s.u, 1e-8);
      EXPECT_NEAR(uv.y(), s.v, 1e-8);
      EXPECT_NEAR(p.norm(), s.range, 1e-10);
      // The geometry camera model agrees up to its wrap of u = W to 0.
      Eigen::Vector2d uv2;
      ASSERT_TRUE(cam.Project(p, &uv2));
      EXPECT_NEAR(cam.WrapDeltaU(uv2.x() - s.u), 0.0, 1e-8);
      EXPECT_NEAR(uv2.y(), s.v, 1e-8);
    }
  }
}

TEST(YutoCalibration, LeverArmsAreMultipliedByTheMountingRotation) {
  // t * Rz(-90) = (-dy, dx, dz) and t * Rx(180) = (dx, -dy, -dz): the script's products.
  const YutoCalibration b = LoadSet("param_b");
  const Eigen::Vector3d tl = b.lidar.lever_arm_m, tc = b.camera.lever_arm_m;
  EXPECT_NEAR((b.imu_from_lidar().translation - Eigen::Vector3d(-tl.y(), tl.x(), tl.z())).norm(), 0, 1e-15);
  EXPECT_NEAR((b.imu_from_cam().translation - Eigen::Vector3d(tc.x(), -tc.y(), -tc.z())).norm(), 0, 1e-15);
  const Mat r_lidar = rotxyz(kLidarB[0], kLidarB[1], kLidarB[2]) * rotxyz(0, 0, -90);
  EXPECT_NEAR((b.imu_from_lidar().rotation.toRotationMatrix() - r_lidar).norm(), 0, 1e-12);
  const Mat r_cam = rotxyz(kCamB[0], kCamB[1], kCamB[2]) * rotxyz(180, 0, 0);
  EXPECT_NEAR((b.imu_from_cam().rotation.toRotationMatrix() - r_cam).norm(), 0, 1e-12);
  // cam_from_lidar is the composition.
  const Eigen::Vector3d p(3, -2, 1);
  EXPECT_NEAR((b.cam_from_lidar() * p - b.imu_from_cam().Inverse() * (b.imu_from_lidar() * p)).norm(), 0,
              1e-12);
}

TEST(YutoCalibration, ReferenceProjectEdgeCases) {
  Eigen::Vector2d uv(-1, -1);
  EXPECT_FALSE(ReferenceProject(Eigen::Vector3d::Zero(), 100, 50, &uv));
  EXPECT_FALSE(ReferenceProject(Eigen::Vector3d(NAN, 1, 1), 100, 50, &uv));
  EXPECT_EQ(uv, Eigen::Vector2d(-1, -1));
  // Straight ahead (+x): centre column, horizon row.
  ASSERT_TRUE(ReferenceProject(Eigen::Vector3d(1, 0, 0), 100, 50, &uv));
  EXPECT_NEAR(uv.x(), 50, 1e-12);
  EXPECT_NEAR(uv.y(), 25, 1e-12);
  // Left (+y) is a quarter to the left of the centre; up (+z) is row 0.
  ASSERT_TRUE(ReferenceProject(Eigen::Vector3d(0, 1, 0), 100, 50, &uv));
  EXPECT_NEAR(uv.x(), 25, 1e-12);
  ASSERT_TRUE(ReferenceProject(Eigen::Vector3d(0, 0, 2), 100, 50, &uv));
  EXPECT_NEAR(uv.y(), 0, 1e-12);
  // Behind with y = -0: the script gives u = W (it does not wrap).
  ASSERT_TRUE(ReferenceProject(Eigen::Vector3d(-1, -0.0, 0), 100, 50, &uv));
  EXPECT_NEAR(uv.x(), 100, 1e-12);
}

TEST(OmegaPhiKappa, ConventionsAreTheDocumentedProducts) {
  const double o = 12.5, p = -31, k = 147;
  EXPECT_NEAR((OpkToRotation(o, p, k, OpkConvention::kRxRyRz) - Rx(o) * Ry(p) * Rz(k)).norm(), 0, 1e-14);
  EXPECT_NEAR((OpkToRotation(o, p, k, OpkConvention::kRzRyRx) - Rz(k) * Ry(p) * Rx(o)).norm(), 0, 1e-14);
  EXPECT_EQ(ParseOpkConvention("rx_ry_rz"), OpkConvention::kRxRyRz);
  EXPECT_EQ(ParseOpkConvention("rz_ry_rx"), OpkConvention::kRzRyRx);
  EXPECT_THROW(ParseOpkConvention("xyz"), InputError);
}

TEST(OmegaPhiKappa, RoundTripsBothConventions) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> a(-179.9, 179.9), b(-89.9, 89.9);
  for (OpkConvention c : {OpkConvention::kRxRyRz, OpkConvention::kRzRyRx}) {
    for (int i = 0; i < 300; ++i) {
      const Eigen::Vector3d opk(a(rng), b(rng), a(rng));
      const Eigen::Vector3d back = RotationToOpk(OpkToRotation(opk.x(), opk.y(), opk.z(), c), c);
      EXPECT_NEAR((back - opk).norm(), 0, 1e-8) << opk.transpose();
    }
    // Gimbal lock: the angles are not unique, the rotation must be.
    for (double phi : {90.0, -90.0}) {
      const Mat r = OpkToRotation(30, phi, -50, c);
      const Eigen::Vector3d back = RotationToOpk(r, c);
      EXPECT_NEAR((OpkToRotation(back.x(), back.y(), back.z(), c) - r).norm(), 0, 1e-9);
    }
  }
}

TEST(YutoCalibration, MalformedXmlNamesTheFile) {
  TempDir t("xml");
  const fs::path bad = t.Write("lidar.lcp", "<boost_serialization><boresights><item>\n<imu_ex>1</imu_ex>");
  const std::string msg = ExpectInputError([&] { ReadLidarCalibration(bad); });
  EXPECT_NE(msg.find(bad.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("malformed XML"), std::string::npos) << msg;
  EXPECT_NE(ExpectInputError([&] { ReadCameraCalibration(bad); }).find(bad.string()), std::string::npos);
}

TEST(YutoCalibration, MissingOrNonNumericElementsNameFileAndElement) {
  TempDir t("elem");
  const fs::path no_ez = t.Write(
      "a.lcp",
      "<r><calibration_parameters><boresights><item><imu_ex>1</imu_ex><imu_ey>2</imu_ey>"
      "<pos_dx>0</pos_dx><pos_dy>0</pos_dy><pos_dz>0</pos_dz></item></boresights>"
      "</calibration_parameters></r>");
  std::string msg = ExpectInputError([&] { ReadLidarCalibration(no_ez); });
  EXPECT_NE(msg.find(no_ez.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("imu_ez"), std::string::npos) << msg;

  const fs::path text = t.Write(
      "b.lcp",
      "<r><boresights><item><imu_ex>1</imu_ex><imu_ey>2x</imu_ey><imu_ez>3</imu_ez>"
      "<pos_dx>0</pos_dx><pos_dy>0</pos_dy><pos_dz>0</pos_dz></item></boresights></r>");
  msg = ExpectInputError([&] { ReadLidarCalibration(text); });
  EXPECT_NE(msg.find("imu_ey"), std::string::npos) << msg;
  EXPECT_NE(msg.find("2x"), std::string::npos) << msg;

  const fs::path no_center = t.Write(
      "c.ccp", "<r><Camera><ID>Ladybug_CameraNo0</ID></Camera><Camera><ID>X</ID></Camera></r>");
  msg = ExpectInputError([&] { ReadCameraCalibration(no_center); });
  EXPECT_NE(msg.find("Ladybug_Center"), std::string::npos) << msg;
  EXPECT_NE(msg.find("Ladybug_CameraNo0"), std::string::npos) << msg;

  const fs::path no_lever = t.Write(
      "d.ccp",
      "<r><Camera><ID> Ladybug_Center </ID><BoresightParameters><Rotation><EX>1</EX><EY>2</EY>"
      "<EZ>3</EZ></Rotation></BoresightParameters></Camera></r>");
  msg = ExpectInputError([&] { ReadCameraCalibration(no_lever); });
  EXPECT_NE(msg.find("LeverArm"), std::string::npos) << msg;

  msg = ExpectInputError([&] { ReadLidarCalibration(t.path / "absent.lcp"); });
  EXPECT_NE(msg.find("absent.lcp"), std::string::npos) << msg;
}

TEST(YutoCalibration, FindCalibrationFile) {
  TempDir t("find");
  EXPECT_NE(ExpectInputError([&] { FindCalibrationFile(t.path, "lcp"); }).find("no *.lcp"),
            std::string::npos);
  // Three levels down is too deep.
  t.Write("a/b/c/lidar.lcp", "x");
  EXPECT_THROW(FindCalibrationFile(t.path, ".lcp"), InputError);
  const fs::path two = t.Write("Calibration files/sub/lidar.LCP", "x");
  EXPECT_EQ(FindCalibrationFile(t.path, "lcp"), two);
  const fs::path one = t.Write("calib/camera.ccp", "x");
  EXPECT_EQ(FindCalibrationFile(t.path, ".ccp"), one);
  t.Write("other.lcp", "x");
  const std::string msg = ExpectInputError([&] { FindCalibrationFile(t.path, "lcp"); });
  EXPECT_NE(msg.find("several"), std::string::npos) << msg;
  EXPECT_NE(msg.find("other.lcp"), std::string::npos) << msg;
  EXPECT_THROW(FindCalibrationFile(t.path / "missing", "lcp"), InputError);
}

}  // namespace
}  // namespace hdpv::io
