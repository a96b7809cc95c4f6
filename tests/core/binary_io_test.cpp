#include "hdpv/core/binary_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include "hdpv/core/error.h"

namespace hdpv::core {
namespace {

TEST(BinaryIo, RoundTripIsBitExact) {
  BinaryWriter w;
  const double awkward[] = {0.1, -0.0, std::numeric_limits<double>::denorm_min(), 1e308,
                            std::numeric_limits<double>::quiet_NaN()};
  for (const double d : awkward) w.Pod(d);
  w.Bool(true);
  w.String(std::string("a\0b", 3));
  w.PodVector(std::vector<int>{3, -1, 7});
  w.Matrix(Eigen::Vector3d(1.0 / 3, 2, 3));
  w.Quaternion(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())));

  BinaryReader r(w.data(), "state.bin");
  for (const double d : awkward) {
    const double got = r.Pod<double>();
    EXPECT_EQ(std::memcmp(&got, &d, sizeof d), 0) << d;
  }
  EXPECT_TRUE(r.Bool());
  EXPECT_EQ(r.String(), std::string("a\0b", 3));
  EXPECT_EQ(r.PodVector<int>(), (std::vector<int>{3, -1, 7}));
  EXPECT_EQ(r.Matrix<Eigen::Vector3d>(), Eigen::Vector3d(1.0 / 3, 2, 3));
  const Eigen::Quaterniond q = r.Quaternion();
  EXPECT_EQ(q.coeffs(),
            Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())).coeffs());
  EXPECT_EQ(r.remaining(), 0u);
}

TEST(BinaryIo, TruncatedInputNamesTheFile) {
  BinaryWriter w;
  w.String("hello world");
  const std::string cut = w.data().substr(0, w.data().size() - 3);
  BinaryReader r(cut, "runs/x.checkpoint/checkpoint.bin");
  try {
    r.String();
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("runs/x.checkpoint/checkpoint.bin"), std::string::npos) << e.what();
  }
}

TEST(BinaryIo, HugeCountIsRefusedWithoutAllocating) {
  BinaryWriter w;
  w.Size(std::numeric_limits<std::uint64_t>::max() / 2);
  w.Pod(1.0);
  BinaryReader r(w.data(), "f");
  EXPECT_THROW(r.PodVector<double>(), InputError);
  BinaryReader r2(w.data(), "f");
  EXPECT_THROW(r2.String(), InputError);
}

TEST(BinaryIo, BadFlagIsRefused) {
  BinaryWriter w;
  w.Pod(static_cast<std::uint8_t>(7));
  BinaryReader r(w.data(), "f");
  EXPECT_THROW(r.Bool(), InputError);
}

TEST(BinaryIo, ChecksumSeesEveryByte) {
  const std::string a = "checkpoint body";
  std::string b = a;
  b[5] ^= 1;
  EXPECT_NE(Fnv1a64(a, a.size()), Fnv1a64(b, b.size()));
  EXPECT_EQ(Fnv1a64(a, 4), Fnv1a64(b, 4));
}

TEST(BinaryIo, StreamedBytesAndChecksumMatchTheBuffer) {
  std::ostringstream sink;
  BinaryWriter streamed(&sink), buffered;
  for (BinaryWriter* w : {&streamed, &buffered}) {
    w->String("header");
    w->PodVector(std::vector<double>{1.5, -2.25});
  }
  EXPECT_EQ(sink.str(), buffered.data());
  EXPECT_TRUE(streamed.data().empty());
  EXPECT_EQ(streamed.size(), buffered.data().size());
  EXPECT_EQ(streamed.checksum(), Fnv1a64(buffered.data(), buffered.data().size()));
}

}  // namespace
}  // namespace hdpv::core
