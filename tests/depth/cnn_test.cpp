#include "hdpv/depth/cnn.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#include "hdpv/core/error.h"

namespace hdpv::depth {
namespace {

TEST(CnnLayer, Conv3x3PadOneMatchesHandComputed) {
  Tensor x(1, 3, 3);
  for (int i = 0; i < 9; ++i) x.data(0, i) = static_cast<float>(i + 1);  // 1..9 row-major
  Eigen::MatrixXf w(1, 9);
  w << 0, 0, 0, 0, 1, 1, 0, 0, 1;  // centre + right + bottom-right
  Eigen::VectorXf b(1);
  b << 0.5f;
  const Tensor y = Forward(Layer::Conv(w, b, 1, 3, 1, 1), x);
  ASSERT_EQ(y.rows, 3);
  ASSERT_EQ(y.cols, 3);
  EXPECT_FLOAT_EQ(y.at(0, 0, 0), 1 + 2 + 5 + 0.5f);
  EXPECT_FLOAT_EQ(y.at(0, 1, 1), 5 + 6 + 9 + 0.5f);
  EXPECT_FLOAT_EQ(y.at(0, 2, 2), 9 + 0.5f);  // right and bottom-right are padding
  EXPECT_FLOAT_EQ(y.at(0, 0, 2), 3 + 0.5f);
}

TEST(CnnLayer, StrideAndDilationAndTwoChannels) {
  Tensor x(2, 4, 4);
  for (int i = 0; i < 16; ++i) {
    x.data(0, i) = static_cast<float>(i);
    x.data(1, i) = 100.f;
  }
  Eigen::MatrixXf w = Eigen::MatrixXf::Zero(1, 18);
  w(0, 0) = 1;       // channel 0, tap (0, 0)
  w(0, 9 + 8) = 2;   // channel 1, tap (2, 2)
  Eigen::VectorXf b = Eigen::VectorXf::Zero(1);
  const Tensor y = Forward(Layer::Conv(w, b, 2, 3, 2, 1), x);
  ASSERT_EQ(y.rows, 2);
  ASSERT_EQ(y.cols, 2);
  EXPECT_FLOAT_EQ(y.at(0, 0, 0), 0 + 200);    // tap (0,0) at (-1,-1) is padding; (1,1) in channel 1
  EXPECT_FLOAT_EQ(y.at(0, 1, 1), 5 + 200);    // (1,1) -> pixel 5; (3,3) in bounds
  const Tensor z = Forward(Layer::Conv(w, b, 2, 3, 1, 2, 2), x);  // dilation 2, pad 2
  EXPECT_FLOAT_EQ(z.at(0, 2, 2), 0 + 0);     // tap (0,0) -> (-2+2.., ) = (0,0) -> 0; (2,2)*2 -> (4,4) out
  EXPECT_FLOAT_EQ(z.at(0, 3, 3), 5 + 0);
  EXPECT_FLOAT_EQ(z.at(0, 0, 0), 0 + 200);   // (0,0) padding; (2,2) channel 1
}

TEST(CnnLayer, ReluAndExp) {
  Tensor x(1, 1, 3);
  x.data << -1.f, 0.f, 2.f;
  const Tensor r = Forward(Layer::Relu(), x);
  EXPECT_EQ(r.data(0, 0), 0.f);
  EXPECT_EQ(r.data(0, 2), 2.f);
  const Tensor e = Forward(Layer::Exp(), x);
  EXPECT_NEAR(e.data(0, 2), std::exp(2.f), 1e-5);
}

TEST(CnnLayer, BilinearUpsampleMatchesPyTorchAlignCornersFalse) {
  Tensor x(1, 2, 2);
  x.data << 0.f, 1.f, 2.f, 3.f;
  const Tensor y = Forward(Layer::Upsample(2), x);
  ASSERT_EQ(y.rows, 4);
  // torch.nn.functional.interpolate([[0,1],[2,3]], scale_factor=2, mode='bilinear')
  const float expect[4][4] = {{0, .25f, .75f, 1}, {.5f, .75f, 1.25f, 1.5f},
                              {1.5f, 1.75f, 2.25f, 2.5f}, {2, 2.25f, 2.75f, 3}};
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) EXPECT_FLOAT_EQ(y.at(0, r, c), expect[r][c]) << r << "," << c;
}

Cnn RandomNet(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.f, 0.3f);
  auto conv = [&](int in, int out, int k, int s, int p, int d = 1) {
    Eigen::MatrixXf w(out, in * k * k);
    for (int i = 0; i < w.size(); ++i) w.data()[i] = n(rng);
    Eigen::VectorXf b(out);
    for (int i = 0; i < out; ++i) b(i) = n(rng);
    return Layer::Conv(w, b, in, k, s, p, d);
  };
  std::vector<Layer> l = {conv(3, 4, 3, 2, 1), Layer::Relu(), conv(4, 5, 3, 2, 1), Layer::Relu(),
                          conv(5, 4, 3, 1, 1), Layer::Relu(), Layer::Upsample(2), conv(4, 3, 3, 1, 2, 2),
                          Layer::Relu(), conv(3, 1, 1, 1, 0), Layer::Upsample(2), Layer::Exp()};
  return Cnn(l, 4, {0.5f, 0.5f, 0.5f}, {0.25f, 0.25f, 0.25f});
}

cv::Mat RandomImage(int rows, int cols, unsigned seed) {
  cv::Mat img(rows, cols, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(img, cv::RNG::UNIFORM, 0, 256);
  return img;
}

TEST(Cnn, HeadMaskedEqualsFullHeadWhereNeeded) {
  const Cnn net = RandomNet(3);
  const Tensor f = net.Body(net.Preprocess(RandomImage(16, 24, 1)));
  EXPECT_EQ(f.rows, 4);
  EXPECT_EQ(f.cols, 6);
  EXPECT_EQ(net.body_stride(), 4);
  EXPECT_EQ(net.feature_channels(), 5);
  const Tensor full = net.Head(f);
  cv::Mat need(16, 24, CV_8U, cv::Scalar(0));
  need.at<uint8_t>(0, 0) = need.at<uint8_t>(7, 13) = need.at<uint8_t>(15, 23) = 1;
  const Tensor part = net.HeadMasked(f, need);
  for (int r = 0; r < 16; ++r)
    for (int c = 0; c < 24; ++c)
      if (need.at<uint8_t>(r, c)) {
        EXPECT_NEAR(part.at(0, r, c), full.at(0, r, c), 1e-5 * full.at(0, r, c));
      }
}

// Found with fuzz/cnn_fuzz (fuzz/corpus/cnn/oom-conv-weight-size.bin): a
// 1024 -> 4096 channel 15 x 15 conv in a 16 KB file allocated its 3.8 GB of
// weights before the file was found short.
TEST(Cnn, LoadRejectsAConvLargerThanTheFileBeforeAllocating) {
  const std::string path = std::string(HDPV_SOURCE_DIR) + "/fuzz/corpus/cnn/oom-conv-weight-size.bin";
  try {
    Cnn::Load(path);
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("layer 1: conv 1024->4096 k15 needs 3774889984 bytes"),
              std::string::npos)
        << e.what();
  }
}

// Found reading cnn_fuzz's call of body_stride(), confirmed by it under UBSan
// (fuzz/corpus/cnn/crash-body-stride-overflow.bin): eleven stride-8 convs in
// the body overflowed the int stride (8^11); the loader now caps the body's
// stride and the network's upsampling at 1024.
TEST(Cnn, LoadRejectsABodyStrideThatWouldOverflow) {
  const std::string path = std::string(HDPV_SOURCE_DIR) + "/fuzz/corpus/cnn/crash-body-stride-overflow.bin";
  try {
    Cnn::Load(path);
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("layer 3: the body's stride or the upsampling exceeds 1024"),
              std::string::npos)
        << e.what();
  }
}

// Every input kept in the fuzz corpus loads or is refused with an InputError.
TEST(Cnn, FuzzCorpusLoadsOrIsRefused) {
  int files = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(HDPV_SOURCE_DIR) + "/fuzz/corpus/cnn")) {
    ++files;
    try {
      const Cnn net = Cnn::Load(entry.path().string());
      EXPECT_GE(net.body_stride(), 1);
    } catch (const InputError&) {
    }
  }
  EXPECT_GE(files, 2);
}

TEST(Cnn, SaveLoadRoundTripAndErrorsNameTheFile) {
  const Cnn net = RandomNet(5);
  const std::string path = (std::filesystem::temp_directory_path() / "hdpv_cnn_test.bin").string();
  net.Save(path);
  const Cnn back = Cnn::Load(path);
  const cv::Mat img = RandomImage(8, 8, 2);
  EXPECT_NEAR((net.Run(img).data - back.Run(img).data).cwiseAbs().maxCoeff(), 0.f, 0.f);

  std::ifstream f(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const std::string bad = path + ".trunc";
  std::ofstream(bad, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  try {
    Cnn::Load(bad);
    FAIL() << "truncated file accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
  }
  bytes[0] = 'X';
  std::ofstream(bad, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  EXPECT_THROW(Cnn::Load(bad), InputError);
  EXPECT_THROW(Cnn::Load(path + ".missing"), InputError);
  std::filesystem::remove(bad);
  std::filesystem::remove(path);
}

// The committed network against the Python reference outputs exported with it.
TEST(Cnn, CommittedModelMatchesPythonTestVector) {
  const std::string dir = std::string(HDPV_SOURCE_DIR) + "/data/models/";
  const Cnn net = Cnn::Load(dir + "panodars_net.bin");
  std::ifstream f(dir + "panodars_testvec.bin", std::ios::binary);
  ASSERT_TRUE(f.good());
  std::string b((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  ASSERT_EQ(b.substr(0, 8), "HDPVTV01");
  size_t pos = 8;
  auto u32 = [&] {
    uint32_t v;
    std::memcpy(&v, b.data() + pos, 4);
    pos += 4;
    return static_cast<int>(v);
  };
  const int h = u32(), w = u32();
  cv::Mat img(h, w, CV_8UC3);
  std::memcpy(img.data, b.data() + pos, static_cast<size_t>(h * w * 3));
  pos += static_cast<size_t>(h * w * 3);
  const int fc = u32(), fh = u32(), fw = u32();
  std::vector<float> feat(static_cast<size_t>(fc * fh * fw));
  std::memcpy(feat.data(), b.data() + pos, feat.size() * 4);
  pos += feat.size() * 4;
  const int oh = u32(), ow = u32();
  std::vector<float> depth(static_cast<size_t>(oh * ow));
  std::memcpy(depth.data(), b.data() + pos, depth.size() * 4);
  pos += depth.size() * 4;
  ASSERT_EQ(pos, b.size());

  const Tensor g = net.Body(net.Preprocess(img));
  ASSERT_EQ(g.channels, fc);
  ASSERT_EQ(g.rows, fh);
  ASSERT_EQ(g.cols, fw);
  float fmax = 0;
  for (int c = 0; c < fc; ++c)
    for (int i = 0; i < fh * fw; ++i) fmax = std::max(fmax, std::abs(g.data(c, i) - feat[c * fh * fw + i]));
  EXPECT_LT(fmax, 1e-4);
  const Tensor d = net.Head(g);
  ASSERT_EQ(d.rows, oh);
  ASSERT_EQ(d.cols, ow);
  float rel = 0;
  for (int i = 0; i < oh * ow; ++i) rel = std::max(rel, std::abs(d.data(0, i) - depth[i]) / depth[i]);
  EXPECT_LT(rel, 1e-4);
}

}  // namespace
}  // namespace hdpv::depth
