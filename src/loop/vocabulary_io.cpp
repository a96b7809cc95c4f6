// Vocabulary file: little-endian, fixed layout
//   "HDPVVOC1"  u32 version(1)  u32 branching  u32 levels  u32 max_iterations
//   u64 seed  u32 training_images  u32 nodes  u32 words
//   nodes x { u8[32] centroid, u32 first_child, u32 num_children, u32 word, f64 idf }
// (52 bytes a node: about 0.6 MB for k = 10, L = 4).
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "hdpv/core/error.h"
#include "hdpv/core/fs.h"
#include "hdpv/loop/vocabulary.h"

namespace hdpv::loop {
namespace {

constexpr char kMagic[8] = {'H', 'D', 'P', 'V', 'V', 'O', 'C', '1'};
constexpr std::uint32_t kVersion = 1;

bool LittleEndianHost() {
  const std::uint32_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

template <class T>
void Put(std::ostream& os, T v) {
  os.write(reinterpret_cast<const char*>(&v), sizeof(T));
}

class Reader {
 public:
  Reader(const std::string& bytes, std::string file) : bytes_(bytes), file_(std::move(file)) {}
  template <class T>
  T Get(const char* what) {
    if (pos_ + sizeof(T) > bytes_.size()) {
      throw InputError(file_ + ": truncated vocabulary file (reading " + what + " at byte " +
                       std::to_string(pos_) + ")");
    }
    T v;
    std::memcpy(&v, bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  size_t remaining() const { return bytes_.size() - pos_; }
  [[noreturn]] void Fail(const std::string& why) const {
    throw InputError(file_ + ": malformed vocabulary file: " + why);
  }

 private:
  const std::string& bytes_;
  std::string file_;
  size_t pos_ = 0;
};

}  // namespace

struct VocabularyIo {
  static void Write(const Vocabulary& v, std::ostream& os) {
    os.write(kMagic, 8);
    Put<std::uint32_t>(os, kVersion);
    Put<std::uint32_t>(os, v.options_.branching);
    Put<std::uint32_t>(os, v.options_.levels);
    Put<std::uint32_t>(os, v.options_.max_iterations);
    Put<std::uint64_t>(os, v.options_.seed);
    Put<std::uint32_t>(os, v.num_training_images_);
    Put<std::uint32_t>(os, static_cast<std::uint32_t>(v.nodes_.size()));
    Put<std::uint32_t>(os, static_cast<std::uint32_t>(v.words_.size()));
    for (const Vocabulary::Node& n : v.nodes_) {
      for (std::uint64_t w : n.centroid) Put<std::uint64_t>(os, w);
      Put<std::uint32_t>(os, n.first_child);
      Put<std::uint32_t>(os, n.num_children);
      Put<std::uint32_t>(os, n.word);
      Put<double>(os, n.idf);
    }
  }

  static Vocabulary Read(const std::string& bytes, const std::string& file) {
    Reader r(bytes, file);
    char magic[8];
    for (char& c : magic) c = r.Get<char>("magic");
    if (std::memcmp(magic, kMagic, 8) != 0) r.Fail("not an hdpv vocabulary (bad magic)");
    const auto version = r.Get<std::uint32_t>("version");
    if (version != kVersion) r.Fail("unsupported version " + std::to_string(version));
    Vocabulary v;
    v.options_.branching = static_cast<int>(r.Get<std::uint32_t>("branching"));
    v.options_.levels = static_cast<int>(r.Get<std::uint32_t>("levels"));
    v.options_.max_iterations = static_cast<int>(r.Get<std::uint32_t>("max_iterations"));
    v.options_.seed = r.Get<std::uint64_t>("seed");
    try {
      v.options_.Check();
    } catch (const core::OptionError& e) {
      r.Fail(std::string("header: ") + e.what());
    }
    v.num_training_images_ = static_cast<int>(r.Get<std::uint32_t>("training_images"));
    const auto num_nodes = r.Get<std::uint32_t>("node count");
    const auto num_words = r.Get<std::uint32_t>("word count");
    if (num_nodes == 0) r.Fail("no nodes");
    // Every word is a leaf: more words than nodes cannot be, and would size words_ from the header alone.
    if (num_words > num_nodes) {
      r.Fail(std::to_string(num_words) + " words but only " + std::to_string(num_nodes) + " nodes");
    }
    if (r.remaining() != static_cast<size_t>(num_nodes) * 52) {
      r.Fail("expected " + std::to_string(num_nodes) + " nodes (" +
             std::to_string(static_cast<size_t>(num_nodes) * 52) + " bytes) after the header, found " +
             std::to_string(r.remaining()) + " bytes");
    }
    v.nodes_.resize(num_nodes);
    v.words_.assign(num_words, Vocabulary::kNoWord);
    std::vector<int> parents(num_nodes, 0);
    for (std::uint32_t i = 0; i < num_nodes; ++i) {
      Vocabulary::Node& n = v.nodes_[i];
      for (std::uint64_t& w : n.centroid) w = r.Get<std::uint64_t>("centroid");
      n.first_child = r.Get<std::uint32_t>("first_child");
      n.num_children = r.Get<std::uint32_t>("num_children");
      n.word = r.Get<std::uint32_t>("word");
      n.idf = r.Get<double>("idf");
      const std::string at = "node " + std::to_string(i) + ": ";
      if (n.num_children > 0) {
        // Children after their parent: the tree has no cycles and Descend terminates.
        if (n.first_child <= i || static_cast<std::uint64_t>(n.first_child) + n.num_children > num_nodes) {
          r.Fail(at + "child range out of bounds");
        }
        if (n.word != Vocabulary::kNoWord) r.Fail(at + "an inner node carries a word");
        for (std::uint32_t c = 0; c < n.num_children; ++c) ++parents[n.first_child + c];
      } else {
        if (n.word >= num_words) r.Fail(at + "leaf word id out of range");
        if (v.words_[n.word] != Vocabulary::kNoWord) r.Fail(at + "word id used twice");
        v.words_[n.word] = i;
        if (!std::isfinite(n.idf) || n.idf < 0) r.Fail(at + "idf is not a finite non-negative number");
      }
    }
    for (std::uint32_t i = 1; i < num_nodes; ++i) {
      if (parents[i] != 1) r.Fail("node " + std::to_string(i) + " has " + std::to_string(parents[i]) + " parents");
    }
    for (std::uint32_t w = 0; w < num_words; ++w) {
      if (v.words_[w] == Vocabulary::kNoWord) r.Fail("word " + std::to_string(w) + " has no leaf");
    }
    return v;
  }
};

void Vocabulary::Save(const std::filesystem::path& path) const {
  HDPV_CHECK(LittleEndianHost(), "vocabulary files are little-endian only");
  HDPV_CHECK(!nodes_.empty(), "saving an empty vocabulary");
  core::WriteFileAtomically(path, [&](std::ostream& os) { VocabularyIo::Write(*this, os); });
}

Vocabulary Vocabulary::Load(const std::filesystem::path& path) {
  HDPV_CHECK(LittleEndianHost(), "vocabulary files are little-endian only");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open vocabulary file");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path.string() + ": cannot read vocabulary file");
  return VocabularyIo::Read(ss.str(), path.string());
}

}  // namespace hdpv::loop
