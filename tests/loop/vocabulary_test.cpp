#include "hdpv/loop/vocabulary.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <random>

#include "hdpv/core/error.h"
#include "hdpv/core/fs.h"
#include "loop_test_util.h"

namespace hdpv::loop {
namespace {

namespace fs = std::filesystem;

std::string ReadBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A folder of the test's own under the temp dir, removed with what the test wrote there.
struct TempFolder {
  fs::path dir = fs::path(::testing::TempDir()) /
                 ("hdpv_loop_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
  TempFolder() {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~TempFolder() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  TempFolder(const TempFolder&) = delete;
  TempFolder& operator=(const TempFolder&) = delete;
  fs::path Path(const std::string& name) const { return dir / name; }
};

Descriptor Flip(Descriptor d, int bit) {
  d[bit / 64] ^= std::uint64_t{1} << (bit % 64);
  return d;
}

TEST(Vocabulary, HammingDistance) {
  Descriptor a{}, b{};
  EXPECT_EQ(HammingDistance(a, b), 0);
  b = Flip(Flip(Flip(b, 0), 100), 255);
  EXPECT_EQ(HammingDistance(a, b), 3);
  Descriptor ones{~0ull, ~0ull, ~0ull, ~0ull};
  EXPECT_EQ(HammingDistance(a, ones), 256);
}

TEST(Vocabulary, DescriptorsFromMatKeepsBytes) {
  cv::Mat m(2, 32, CV_8U);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 32; ++c) m.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(r * 32 + c);
  const auto d = DescriptorsFromMat(m);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[1][0] & 0xff, 32u);  // little-endian: byte 0 is the low byte
  EXPECT_THROW(DescriptorsFromMat(cv::Mat(2, 16, CV_8U)), ContractError);
  EXPECT_TRUE(DescriptorsFromMat(cv::Mat()).empty());
}

// Two well separated groups: k = 2, L = 1 must find them, with the bitwise
// majority of each group as its centroid.
TEST(Vocabulary, KMajorityFindsGroupsAndMajorityCentroids) {
  std::mt19937 rng(1);
  std::uniform_int_distribution<int> bit(0, 255);
  const Descriptor zero{}, ones{~0ull, ~0ull, ~0ull, ~0ull};
  std::vector<std::vector<Descriptor>> images(4);
  for (int i = 0; i < 40; ++i) {
    // Each member differs from its prototype in 5 random bits: the majority is the prototype.
    Descriptor a = zero, b = ones;
    for (int f = 0; f < 5; ++f) {
      a = Flip(a, bit(rng));
      b = Flip(b, bit(rng));
    }
    images[i % 4].push_back(a);
    images[i % 4].push_back(b);
  }
  VocabularyOptions o;
  o.branching = 2;
  o.levels = 1;
  const Vocabulary v = Vocabulary::Train(images, o);
  ASSERT_EQ(v.NumWords(), 2);
  const WordId wz = v.Transform(zero), wo = v.Transform(ones);
  EXPECT_NE(wz, wo);
  for (const auto& im : images)
    for (const Descriptor& d : im) EXPECT_EQ(v.Transform(d), HammingDistance(d, zero) < 128 ? wz : wo);
  // Both words occur in every image: idf = log(4/4) = 0.
  EXPECT_DOUBLE_EQ(v.WordWeight(wz), 0.0);
}

TEST(Vocabulary, TrainingIsDeterministic) {
  const TempFolder tmp;
  const Vocabulary a = testing::SmallVocabulary(5);
  const Vocabulary b = testing::SmallVocabulary(5);
  const Vocabulary c = testing::SmallVocabulary(6);
  EXPECT_TRUE(a == b);
  EXPECT_FALSE(a == c);
  EXPECT_GT(a.NumWords(), 300);
  a.Save(tmp.Path("det_a.voc"));
  b.Save(tmp.Path("det_b.voc"));
  EXPECT_EQ(ReadBytes(tmp.Path("det_a.voc")), ReadBytes(tmp.Path("det_b.voc")));
}

TEST(Vocabulary, SaveLoadRoundTrip) {
  const TempFolder tmp;
  const Vocabulary v = testing::SmallVocabulary();
  const fs::path p = tmp.Path("roundtrip.voc");
  v.Save(p);
  const Vocabulary w = Vocabulary::Load(p);
  EXPECT_TRUE(v == w);
  EXPECT_EQ(w.options().branching, 8);
  EXPECT_EQ(w.num_training_images(), 10);
  const auto desc = testing::Orb(testing::RandomTexturedImage(77));
  BowVector bv, bw;
  FeatureVector fv, fw;
  v.Transform(desc, &bv, &fv);
  w.Transform(desc, &bw, &fw);
  ASSERT_EQ(bv.size(), bw.size());
  for (size_t i = 0; i < bv.size(); ++i) {
    EXPECT_EQ(bv[i].word, bw[i].word);
    EXPECT_EQ(bv[i].weight, bw[i].weight);
  }
  EXPECT_EQ(fv, fw);
}

TEST(Vocabulary, LoadRejectsBadFilesNamingThem) {
  const TempFolder tmp;
  const Vocabulary v = testing::SmallVocabulary();
  const fs::path good = tmp.Path("good.voc");
  v.Save(good);
  const std::string bytes = ReadBytes(good);
  auto expect_input_error = [](const fs::path& p, const std::string& needle) {
    try {
      Vocabulary::Load(p);
      ADD_FAILURE() << "no error for " << p;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const fs::path truncated = tmp.Path("truncated.voc");
  core::WriteFileAtomically(truncated, [&](std::ostream& os) { os << bytes.substr(0, bytes.size() - 7); });
  expect_input_error(truncated, "bytes");
  const fs::path magic = tmp.Path("magic.voc");
  core::WriteFileAtomically(magic, [&](std::ostream& os) { os << "XXXX" << bytes.substr(4); });
  expect_input_error(magic, "magic");
  // A child range pointing back at the root would make Descend loop forever.
  std::string cyclic = bytes;
  const size_t root_first_child = 44 + 32;
  std::memset(&cyclic[root_first_child], 0, 4);
  const fs::path cyc = tmp.Path("cyclic.voc");
  core::WriteFileAtomically(cyc, [&](std::ostream& os) { os << cyclic; });
  expect_input_error(cyc, "child range");
  expect_input_error(tmp.Path("missing.voc"), "cannot open");
}

// Found by fuzz/vocabulary_fuzz (fuzz/corpus/vocabulary/oom-word-count): a
// header claiming 3.6e9 words sized the word table (14 GB) before any check.
TEST(Vocabulary, LoadRejectsMoreWordsThanNodesBeforeAllocating) {
  const TempFolder tmp;
  const fs::path good = tmp.Path("words_good.voc");
  testing::SmallVocabulary().Save(good);
  std::string bytes = ReadBytes(good);
  const std::uint32_t words = 0xd8000004u;
  std::memcpy(&bytes[40], &words, 4);  // header: magic, version, k, L, iterations, seed, images, nodes, words
  const fs::path bad = tmp.Path("words_bad.voc");
  core::WriteFileAtomically(bad, [&](std::ostream& os) { os << bytes; });
  try {
    Vocabulary::Load(bad);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("3623878660 words but only"), std::string::npos) << e.what();
  }
}

// Every input kept in the fuzz corpus (seeds and findings) loads or is
// refused with an InputError, and a loaded vocabulary can be used.
TEST(Vocabulary, FuzzCorpusLoadsOrIsRefused) {
  const fs::path dir = fs::path(HDPV_SOURCE_DIR) / "fuzz" / "corpus" / "vocabulary";
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    ++files;
    try {
      const Vocabulary v = Vocabulary::Load(entry.path());
      BowVector bow;
      v.Transform({Descriptor{}, Descriptor{~0ull, ~0ull, ~0ull, ~0ull}}, &bow);
    } catch (const InputError&) {
    }
  }
  EXPECT_GE(files, 2);
}

TEST(Vocabulary, TransformOfAnImage) {
  const Vocabulary v = testing::SmallVocabulary();
  const auto desc = testing::Orb(testing::RandomTexturedImage(42));
  ASSERT_GT(desc.size(), 300u);
  BowVector bow;
  FeatureVector fv;
  v.Transform(desc, &bow, &fv, 1);
  ASSERT_FALSE(bow.empty());
  double sum = 0;
  for (size_t i = 0; i < bow.size(); ++i) {
    EXPECT_GT(bow[i].weight, 0);
    if (i > 0) {
      EXPECT_LT(bow[i - 1].word, bow[i].word);
    }
    sum += bow[i].weight;
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
  // Each word's weight is proportional to count * idf.
  std::map<WordId, int> count;
  for (const Descriptor& d : desc) ++count[v.Transform(d)];
  const BowEntry& e0 = bow.front();
  const BowEntry& e1 = bow.back();
  EXPECT_NEAR(e0.weight / e1.weight,
              count[e0.word] * v.WordWeight(e0.word) / (count[e1.word] * v.WordWeight(e1.word)), 1e-9);
  // The direct index covers every feature exactly once.
  std::vector<int> seen;
  for (const auto& [node, feats] : fv) seen.insert(seen.end(), feats.begin(), feats.end());
  std::sort(seen.begin(), seen.end());
  std::vector<int> all(desc.size());
  std::iota(all.begin(), all.end(), 0);
  EXPECT_EQ(seen, all);
  EXPECT_GT(fv.size(), 4u);
  EXPECT_LE(fv.size(), static_cast<size_t>(8 * 8));  // nodes at depth 2 of a k = 8 tree
}

TEST(Vocabulary, ScoreL1) {
  const BowVector a{{1, 0.5}, {3, 0.5}};
  const BowVector b{{2, 0.25}, {3, 0.75}};
  const BowVector c{{5, 1.0}};
  // 1 - 0.5 (0.5 + 0.25 + 0.25) = 0.5
  EXPECT_NEAR(ScoreL1(a, b), 0.5, 1e-15);
  EXPECT_NEAR(ScoreL1(b, a), 0.5, 1e-15);
  EXPECT_NEAR(ScoreL1(a, a), 1.0, 1e-15);
  EXPECT_EQ(ScoreL1(a, c), 0.0);
  EXPECT_EQ(ScoreL1(a, {}), 0.0);
}

TEST(Vocabulary, OptionsCheck) {
  VocabularyOptions o;
  o.branching = 1;
  EXPECT_THROW(o.Check(), core::OptionError);
  o = {};
  o.levels = 0;
  EXPECT_THROW(o.Check(), core::OptionError);
  EXPECT_THROW(Vocabulary::Train({}, VocabularyOptions{}), ContractError);
}

}  // namespace
}  // namespace hdpv::loop
