#include "hdpv/depth/cnn.h"

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdint>
#include <algorithm>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>

#include "hdpv/core/error.h"
#include "hdpv/core/fs.h"

namespace hdpv::depth {
namespace {

constexpr char kMagic[8] = {'H', 'D', 'P', 'V', 'C', 'N', 'N', '1'};
constexpr char kEnd[8] = {'H', 'D', 'P', 'V', 'E', 'N', 'D', '!'};

// Conv input coordinate of output (y, x), kernel tap (ky, kx).
inline int Tap(int o, int k, const Layer& l) { return o * l.stride - l.pad + k * l.dilation; }

// im2col restricted to the listed output pixels (indices into out_rows x out_cols),
// rows ordered (ky, kx, channel): each tap copies one contiguous pixel column.
Eigen::MatrixXf Im2Col(const Layer& l, const Tensor& x, int out_cols, const int* pixels, size_t n) {
  const int k = l.kernel, in = l.in;
  Eigen::MatrixXf col(in * k * k, static_cast<Eigen::Index>(n));
  for (size_t j = 0; j < n; ++j) {
    const int oy = pixels[j] / out_cols, ox = pixels[j] % out_cols;
    float* dst = col.col(static_cast<Eigen::Index>(j)).data();
    for (int ky = 0; ky < k; ++ky) {
      const int iy = Tap(oy, ky, l);
      for (int kx = 0; kx < k; ++kx, dst += in) {
        const int ix = Tap(ox, kx, l);
        if (iy >= 0 && iy < x.rows && ix >= 0 && ix < x.cols) {
          std::memcpy(dst, x.data.col(iy * x.cols + ix).data(), sizeof(float) * in);
        } else {
          std::fill(dst, dst + in, 0.f);
        }
      }
    }
  }
  return col;
}

// Output pixels per GEMM: the im2col block stays in cache, and the chunks are
// spread over the cores. The chunking is fixed (not per thread count), so
// every column is computed the same way on any machine load.
constexpr size_t kConvChunk = 256;

Tensor ConvAt(const Layer& l, const Tensor& x, const std::vector<int>& pixels) {
  HDPV_CHECK(x.channels == l.in, "conv expects " << l.in << " channels, got " << x.channels);
  const cv::Size os = OutputSize(l, x.rows, x.cols);
  Tensor y(l.out, os.height, os.width);
  if (pixels.empty()) return y;
  const size_t n = pixels.size();
  const int chunks = static_cast<int>((n + kConvChunk - 1) / kConvChunk);
  auto body = [&](const cv::Range& range) {
    for (int ch = range.start; ch < range.end; ++ch) {
      const size_t a = static_cast<size_t>(ch) * kConvChunk, m = std::min(n, a + kConvChunk) - a;
      const Eigen::MatrixXf col = Im2Col(l, x, os.width, pixels.data() + a, m);
      Eigen::MatrixXf r(l.out, static_cast<Eigen::Index>(m));
      r.noalias() = l.weight_tap * col;
      r.colwise() += l.bias;
      for (size_t j = 0; j < m; ++j) y.data.col(pixels[a + j]) = r.col(static_cast<Eigen::Index>(j));
    }
  };
  if (chunks > 1) cv::parallel_for_(cv::Range(0, chunks), body);
  else body(cv::Range(0, chunks));
  return y;
}

struct BilinearTap {
  int i0, i1;
  float w1;
};

// PyTorch's area_pixel_compute_source_index for align_corners = false.
BilinearTap SourceTap(int dst, int factor, int in_size) {
  float src = (dst + 0.5f) / static_cast<float>(factor) - 0.5f;
  if (src < 0.f) src = 0.f;
  const int i0 = static_cast<int>(src);
  const int i1 = i0 + (i0 < in_size - 1 ? 1 : 0);
  return {i0, i1, src - static_cast<float>(i0)};
}

Tensor UpsampleBilinear(const Tensor& x, int f) {
  Tensor y(x.channels, x.rows * f, x.cols * f);
  std::vector<BilinearTap> tx(y.cols);
  for (int c = 0; c < y.cols; ++c) tx[c] = SourceTap(c, f, x.cols);
  cv::parallel_for_(cv::Range(0, y.rows), [&](const cv::Range& rows) {
    for (int r = rows.start; r < rows.end; ++r) {
      const BilinearTap ty = SourceTap(r, f, x.rows);
      for (int c = 0; c < y.cols; ++c) {
        const BilinearTap& t = tx[c];
        const int a = ty.i0 * x.cols, b = ty.i1 * x.cols;
        y.data.col(r * y.cols + c) =
            (1 - ty.w1) * ((1 - t.w1) * x.data.col(a + t.i0) + t.w1 * x.data.col(a + t.i1)) +
            ty.w1 * ((1 - t.w1) * x.data.col(b + t.i0) + t.w1 * x.data.col(b + t.i1));
      }
    }
  });
  return y;
}

// Layer computed at the listed output pixels only (others 0).
Tensor ForwardAt(const Layer& l, const Tensor& x, const std::vector<int>& pixels) {
  if (l.type == LayerType::kConv) return ConvAt(l, x, pixels);
  const cv::Size os = OutputSize(l, x.rows, x.cols);
  Tensor y(x.channels, os.height, os.width);
  for (const int p : pixels) {
    if (l.type == LayerType::kRelu) {
      y.data.col(p) = x.data.col(p).cwiseMax(0.f);
    } else if (l.type == LayerType::kExp) {
      y.data.col(p) = x.data.col(p).array().exp();
    } else {
      const BilinearTap ty = SourceTap(p / os.width, l.factor, x.rows);
      const BilinearTap t = SourceTap(p % os.width, l.factor, x.cols);
      const int a = ty.i0 * x.cols, b = ty.i1 * x.cols;
      y.data.col(p) = (1 - ty.w1) * ((1 - t.w1) * x.data.col(a + t.i0) + t.w1 * x.data.col(a + t.i1)) +
                      ty.w1 * ((1 - t.w1) * x.data.col(b + t.i0) + t.w1 * x.data.col(b + t.i1));
    }
  }
  return y;
}

std::vector<int> MaskPixels(const cv::Mat& mask) {
  std::vector<int> px;
  for (int r = 0; r < mask.rows; ++r) {
    const uint8_t* m = mask.ptr<uint8_t>(r);
    for (int c = 0; c < mask.cols; ++c)
      if (m[c]) px.push_back(r * mask.cols + c);
  }
  return px;
}

class Reader {
 public:
  Reader(std::string bytes, std::string path) : b_(std::move(bytes)), path_(std::move(path)) {}
  template <class T>
  T Get(const char* what) {
    HDPV_INPUT_CHECK(pos_ + sizeof(T) <= b_.size(),
                     path_ << ": truncated weight file (reading " << what << " at byte " << pos_ << ")");
    T v;
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  uint32_t U32(const char* what, uint32_t max) {
    const uint32_t v = Get<uint32_t>(what);
    HDPV_INPUT_CHECK(v <= max, path_ << ": " << what << " = " << v << " is out of range (max " << max << ")");
    return v;
  }
  void Floats(float* dst, size_t n, const char* what) {
    HDPV_INPUT_CHECK(pos_ + 4 * n <= b_.size(), path_ << ": truncated weight file (reading " << what << ")");
    std::memcpy(dst, b_.data() + pos_, 4 * n);
    for (size_t i = 0; i < n; ++i)
      HDPV_INPUT_CHECK(std::isfinite(dst[i]), path_ << ": non-finite value in " << what);
    pos_ += 4 * n;
  }
  bool Match(const char (&tag)[8]) {
    if (pos_ + 8 > b_.size() || std::memcmp(b_.data() + pos_, tag, 8) != 0) return false;
    pos_ += 8;
    return true;
  }
  bool AtEnd() const { return pos_ == b_.size(); }
  size_t Remaining() const { return b_.size() - pos_; }
  const std::string& path() const { return path_; }

 private:
  std::string b_;
  std::string path_;
  size_t pos_ = 0;
};

void PutU32(std::ostream& os, uint32_t v) { os.write(reinterpret_cast<const char*>(&v), 4); }
void PutFloats(std::ostream& os, const float* p, size_t n) { os.write(reinterpret_cast<const char*>(p), 4 * n); }

}  // namespace

Layer Layer::Conv(Eigen::MatrixXf weight, Eigen::VectorXf bias, int in, int kernel, int stride, int pad,
                  int dilation) {
  Layer l;
  l.type = LayerType::kConv;
  l.in = in;
  l.out = static_cast<int>(weight.rows());
  l.kernel = kernel;
  l.stride = stride;
  l.pad = pad;
  l.dilation = dilation;
  HDPV_CHECK(weight.cols() == in * kernel * kernel, "conv weight has " << weight.cols() << " columns");
  HDPV_CHECK(bias.size() == l.out, "conv bias size " << bias.size());
  HDPV_CHECK(kernel > 0 && stride > 0 && pad >= 0 && dilation > 0, "bad conv geometry");
  l.weight = std::move(weight);
  l.bias = std::move(bias);
  l.weight_tap.resize(l.out, in * kernel * kernel);
  for (int c = 0; c < in; ++c)
    for (int t = 0; t < kernel * kernel; ++t) l.weight_tap.col(t * in + c) = l.weight.col(c * kernel * kernel + t);
  return l;
}
Layer Layer::Relu() { return Layer{}; }
Layer Layer::Upsample(int factor) {
  HDPV_CHECK(factor >= 1, "upsample factor " << factor);
  Layer l;
  l.type = LayerType::kUpsample;
  l.factor = factor;
  return l;
}
Layer Layer::Exp() {
  Layer l;
  l.type = LayerType::kExp;
  return l;
}

cv::Size OutputSize(const Layer& l, int rows, int cols) {
  switch (l.type) {
    case LayerType::kConv: {
      const int span = l.dilation * (l.kernel - 1) + 1;
      return {(cols + 2 * l.pad - span) / l.stride + 1, (rows + 2 * l.pad - span) / l.stride + 1};
    }
    case LayerType::kUpsample:
      return {cols * l.factor, rows * l.factor};
    default:
      return {cols, rows};
  }
}

Tensor Forward(const Layer& l, const Tensor& x) {
  switch (l.type) {
    case LayerType::kConv: {
      const cv::Size os = OutputSize(l, x.rows, x.cols);
      std::vector<int> all(static_cast<size_t>(os.area()));
      for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
      return ConvAt(l, x, all);
    }
    case LayerType::kRelu: {
      Tensor y = x;
      y.data = y.data.cwiseMax(0.f);
      return y;
    }
    case LayerType::kUpsample:
      return UpsampleBilinear(x, l.factor);
    case LayerType::kExp: {
      Tensor y = x;
      y.data = y.data.array().exp();
      return y;
    }
  }
  HDPV_CHECK(false, "unknown layer type");
}

Tensor ForwardMasked(const Layer& l, const Tensor& x, const cv::Mat& out_mask) {
  const cv::Size os = OutputSize(l, x.rows, x.cols);
  HDPV_CHECK(out_mask.size() == os && out_mask.type() == CV_8U, "layer mask size mismatch");
  return ForwardAt(l, x, MaskPixels(out_mask));
}

cv::Mat InputMask(const Layer& l, const cv::Mat& out_mask, int in_rows, int in_cols) {
  cv::Mat in(in_rows, in_cols, CV_8U, cv::Scalar(0));
  if (l.type == LayerType::kRelu || l.type == LayerType::kExp) {
    out_mask.copyTo(in);
    return in;
  }
  for (int r = 0; r < out_mask.rows; ++r) {
    const uint8_t* m = out_mask.ptr<uint8_t>(r);
    for (int c = 0; c < out_mask.cols; ++c) {
      if (!m[c]) continue;
      if (l.type == LayerType::kUpsample) {
        const BilinearTap ty = SourceTap(r, l.factor, in_rows), tx = SourceTap(c, l.factor, in_cols);
        in.at<uint8_t>(ty.i0, tx.i0) = in.at<uint8_t>(ty.i0, tx.i1) = 1;
        in.at<uint8_t>(ty.i1, tx.i0) = in.at<uint8_t>(ty.i1, tx.i1) = 1;
        continue;
      }
      for (int ky = 0; ky < l.kernel; ++ky) {
        const int iy = Tap(r, ky, l);
        if (iy < 0 || iy >= in_rows) continue;
        for (int kx = 0; kx < l.kernel; ++kx) {
          const int ix = Tap(c, kx, l);
          if (ix >= 0 && ix < in_cols) in.at<uint8_t>(iy, ix) = 1;
        }
      }
    }
  }
  return in;
}

Cnn::Cnn(std::vector<Layer> layers, int body_layers, std::vector<float> mean, std::vector<float> stddev)
    : layers_(std::move(layers)), body_layers_(body_layers), mean_(std::move(mean)), std_(std::move(stddev)) {
  HDPV_CHECK(body_layers_ > 0 && body_layers_ < static_cast<int>(layers_.size()),
             "body_layers " << body_layers_ << " of " << layers_.size());
  HDPV_CHECK(mean_.size() == 3 && std_.size() == 3, "normalisation needs 3 channels");
  int channels = 3;
  for (const Layer& l : layers_) {
    if (l.type != LayerType::kConv) continue;
    HDPV_CHECK(l.in == channels, "conv expects " << l.in << " channels after " << channels);
    channels = l.out;
  }
  HDPV_CHECK(channels == 1, "the network must end with one depth channel, has " << channels);
}

Cnn Cnn::Load(const std::string& path) {
  core::RequireFile(path, "depth network weights");
  std::ifstream f(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  HDPV_INPUT_CHECK(f.good() || f.eof(), path << ": cannot read");
  Reader rd(std::move(bytes), path);
  HDPV_INPUT_CHECK(rd.Match(kMagic), path << ": not an hdpv CNN weight file (magic HDPVCNN1 missing)");
  const uint32_t n = rd.U32("num_layers", 256);
  const uint32_t body = rd.U32("body_layers", n);
  const uint32_t in_ch = rd.U32("in_channels", 3);
  HDPV_INPUT_CHECK(in_ch == 3, path << ": in_channels must be 3, is " << in_ch);
  std::vector<float> mean(3), sd(3);
  rd.Floats(mean.data(), 3, "mean");
  rd.Floats(sd.data(), 3, "std");
  for (float s : sd) HDPV_INPUT_CHECK(s > 0, path << ": std must be > 0");
  std::vector<Layer> layers;
  int channels = 3;
  for (uint32_t i = 0; i < n; ++i) {
    const uint32_t type = rd.U32("layer type", 4);
    if (type == 1) {
      const int in = static_cast<int>(rd.U32("conv in", 4096));
      const int out = static_cast<int>(rd.U32("conv out", 4096));
      const int k = static_cast<int>(rd.U32("conv kernel", 15));
      const int s = static_cast<int>(rd.U32("conv stride", 8));
      const int p = static_cast<int>(rd.U32("conv pad", 16));
      const int d = static_cast<int>(rd.U32("conv dilation", 16));
      HDPV_INPUT_CHECK(in == channels && out > 0 && k > 0 && s > 0 && d > 0,
                       path << ": layer " << i << ": conv " << in << "->" << out << " k" << k
                            << " does not follow " << channels << " channels");
      // The header alone must not size the weights: 4096 x 4096 x 15 x 15 floats are 15 GB.
      const size_t floats = static_cast<size_t>(out) * (static_cast<size_t>(in) * k * k + 1);
      HDPV_INPUT_CHECK(floats <= rd.Remaining() / 4, path << ": truncated weight file (layer " << i
                                                          << ": conv " << in << "->" << out << " k" << k
                                                          << " needs " << 4 * floats << " bytes, "
                                                          << rd.Remaining() << " left)");
      // Stored (out, in, ky, kx) row-major = our out x (in*k*k) row-major.
      Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> w(out, in * k * k);
      rd.Floats(w.data(), static_cast<size_t>(w.size()), "conv weight");
      Eigen::VectorXf b(out);
      rd.Floats(b.data(), static_cast<size_t>(out), "conv bias");
      layers.push_back(Layer::Conv(w, b, in, k, s, p, d));
      channels = out;
    } else if (type == 2) {
      layers.push_back(Layer::Relu());
    } else if (type == 3) {
      const int fct = static_cast<int>(rd.U32("upsample factor", 16));
      HDPV_INPUT_CHECK(fct >= 1, path << ": layer " << i << ": upsample factor 0");
      layers.push_back(Layer::Upsample(fct));
    } else if (type == 4) {
      layers.push_back(Layer::Exp());
    } else {
      HDPV_INPUT_CHECK(false, path << ": layer " << i << ": unknown type " << type);
    }
  }
  HDPV_INPUT_CHECK(rd.Match(kEnd) && rd.AtEnd(), path << ": missing end marker HDPVEND! (or trailing bytes)");
  HDPV_INPUT_CHECK(channels == 1, path << ": network ends with " << channels << " channels, expected 1");
  HDPV_INPUT_CHECK(body >= 1 && body < n, path << ": body_layers " << body << " must split " << n << " layers");
  // Sizes are ints: the body's stride and the network's upsampling must stay far from overflowing them.
  constexpr int64_t kMaxScale = 1024;
  int64_t stride = 1, upsample = 1;
  for (uint32_t i = 0; i < n; ++i) {
    if (layers[i].type == LayerType::kConv && i < body) stride *= layers[i].stride;
    if (layers[i].type == LayerType::kUpsample) upsample *= layers[i].factor;
    HDPV_INPUT_CHECK(
        stride <= kMaxScale && upsample <= kMaxScale,
        path << ": layer " << i << ": the body's stride or the upsampling exceeds " << kMaxScale);
  }
  return Cnn(std::move(layers), static_cast<int>(body), mean, sd);
}

void Cnn::Save(const std::string& path) const {
  core::WriteFileAtomically(path, [&](std::ostream& os) {
    os.write(kMagic, 8);
    PutU32(os, static_cast<uint32_t>(layers_.size()));
    PutU32(os, static_cast<uint32_t>(body_layers_));
    PutU32(os, 3);
    PutFloats(os, mean_.data(), 3);
    PutFloats(os, std_.data(), 3);
    for (const Layer& l : layers_) {
      PutU32(os, static_cast<uint32_t>(l.type));
      if (l.type == LayerType::kConv) {
        for (int v : {l.in, l.out, l.kernel, l.stride, l.pad, l.dilation}) PutU32(os, static_cast<uint32_t>(v));
        const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> w = l.weight;
        PutFloats(os, w.data(), static_cast<size_t>(w.size()));
        PutFloats(os, l.bias.data(), static_cast<size_t>(l.bias.size()));
      } else if (l.type == LayerType::kUpsample) {
        PutU32(os, static_cast<uint32_t>(l.factor));
      }
    }
    os.write(kEnd, 8);
  });
}

Tensor Cnn::Preprocess(const cv::Mat& bgr) const {
  HDPV_CHECK(bgr.type() == CV_8UC3, "network input must be CV_8UC3");
  Tensor t(3, bgr.rows, bgr.cols);
  for (int r = 0; r < bgr.rows; ++r) {
    const cv::Vec3b* p = bgr.ptr<cv::Vec3b>(r);
    for (int c = 0; c < bgr.cols; ++c)
      for (int ch = 0; ch < 3; ++ch)  // RGB order: channel ch reads BGR index 2 - ch
        t.data(ch, r * bgr.cols + c) = (p[c][2 - ch] / 255.f - mean_[ch]) / std_[ch];
  }
  return t;
}

Tensor Cnn::Body(const Tensor& input) const {
  Tensor x = input;
  for (int i = 0; i < body_layers_; ++i) x = Forward(layers_[i], x);
  return x;
}

Tensor Cnn::Head(const Tensor& features) const {
  Tensor x = features;
  for (size_t i = body_layers_; i < layers_.size(); ++i) x = Forward(layers_[i], x);
  return x;
}

Tensor Cnn::HeadMasked(const Tensor& features, const cv::Mat& need) const {
  return HeadMasked(features, PlanHead(features.rows, features.cols, need));
}

HeadPlan Cnn::PlanHead(int feature_rows, int feature_cols, const cv::Mat& need) const {
  // Walk back from the output to find what each head layer must compute.
  const size_t n = layers_.size() - body_layers_;
  HeadPlan plan;
  plan.feature_size = cv::Size(feature_cols, feature_rows);
  std::vector<cv::Size> in_size(n);
  plan.out_size.resize(n);
  cv::Size s = plan.feature_size;
  for (size_t i = 0; i < n; ++i) {
    in_size[i] = s;
    s = plan.out_size[i] = OutputSize(layers_[body_layers_ + i], s.height, s.width);
  }
  HDPV_CHECK(need.size() == s && need.type() == CV_8U, "need mask " << need.size() << " != head output " << s);
  plan.pixels.resize(n);
  cv::Mat m = need;
  for (size_t i = n; i-- > 0;) {
    plan.pixels[i] = MaskPixels(m);
    m = InputMask(layers_[body_layers_ + i], m, in_size[i].height, in_size[i].width);
  }
  return plan;
}

Tensor Cnn::HeadMasked(const Tensor& features, const HeadPlan& plan) const {
  HDPV_CHECK(features.rows == plan.feature_size.height && features.cols == plan.feature_size.width,
             "features do not match the head plan");
  Tensor x = features;
  for (size_t i = 0; i < plan.pixels.size(); ++i) x = ForwardAt(layers_[body_layers_ + i], x, plan.pixels[i]);
  return x;
}

int Cnn::body_stride() const {
  int s = 1;
  for (int i = 0; i < body_layers_; ++i)
    if (layers_[i].type == LayerType::kConv) s *= layers_[i].stride;
  return s;
}

int Cnn::feature_channels() const {
  int c = 3;
  for (int i = 0; i < body_layers_; ++i)
    if (layers_[i].type == LayerType::kConv) c = layers_[i].out;
  return c;
}

cv::Size Cnn::HeadOutputSize(int rows, int cols) const {
  cv::Size s(cols, rows);
  for (size_t i = body_layers_; i < layers_.size(); ++i) s = OutputSize(layers_[i], s.height, s.width);
  return s;
}

}  // namespace hdpv::depth
