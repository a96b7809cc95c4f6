// Checkpoint state of the loop closer: the keyframe database, the
// consistency groups, the memoised BoW / direct-index vectors and counters.
#include <algorithm>

#include "hdpv/loop/keyframe_database.h"
#include "hdpv/loop/loop_closer.h"
#include "hdpv/mapping/state_io.h"

namespace hdpv::loop {
namespace {

constexpr std::uint32_t kLoopTag = 0x4c4f4f50;  // "LOOP"

void WriteBow(core::BinaryWriter* w, const BowVector& bow) {
  w->Size(bow.size());
  for (const BowEntry& e : bow) {
    w->Pod(e.word);
    w->Pod(e.weight);
  }
}

BowVector ReadBow(core::BinaryReader* r) {
  BowVector bow(r->Size(sizeof(WordId) + sizeof(double)));
  for (BowEntry& e : bow) {
    e.word = r->Pod<WordId>();
    e.weight = r->Pod<double>();
  }
  return bow;
}

template <class Map>
std::vector<typename Map::key_type> SortedKeys(const Map& m) {
  std::vector<typename Map::key_type> keys;
  keys.reserve(m.size());
  for (const auto& entry : m) keys.push_back(entry.first);
  std::sort(keys.begin(), keys.end());
  return keys;
}

}  // namespace

void KeyframeDatabase::Save(core::BinaryWriter* w) const {
  // The inverted lists as they are (word order, then posting order); each
  // keyframe's word list is rebuilt from them.
  w->Size(index_.size());
  for (const WordId word : SortedKeys(index_)) {
    const std::vector<Posting>& list = index_.at(word);
    w->Pod(word);
    w->Size(list.size());
    for (const Posting& p : list) {
      mapping::WriteId(w, p.keyframe);
      w->Pod(p.weight);
    }
  }
}

void KeyframeDatabase::Load(core::BinaryReader* r) {
  index_.clear();
  words_.clear();
  const size_t n = r->Size(sizeof(WordId) + sizeof(std::uint64_t));
  for (size_t i = 0; i < n; ++i) {
    const WordId word = r->Pod<WordId>();
    std::vector<Posting>& list = index_[word];
    if (!list.empty()) r->Fail("corrupt keyframe database: word " + std::to_string(word) + " twice");
    list.resize(r->Size(sizeof(KeyframeId::value_type) + sizeof(double)));
    for (Posting& p : list) {
      p.keyframe = mapping::ReadId<KeyframeId>(r);
      p.weight = r->Pod<double>();
      if (!p.keyframe.Valid()) r->Fail("corrupt keyframe database: invalid keyframe id");
      words_[p.keyframe].push_back(word);
    }
    if (list.empty()) r->Fail("corrupt keyframe database: empty list of word " + std::to_string(word));
  }
}

void LoopConsistencyChecker::Save(core::BinaryWriter* w) const {
  w->Size(previous_.size());
  for (const Group& g : previous_) {
    std::vector<KeyframeId> members(g.members.begin(), g.members.end());
    std::sort(members.begin(), members.end());
    mapping::WriteIds(w, members);
    w->Pod(g.count);
  }
}

void LoopConsistencyChecker::Load(core::BinaryReader* r) {
  previous_.assign(r->Size(sizeof(std::uint64_t) + sizeof(int)), Group());
  for (Group& g : previous_) {
    const std::vector<KeyframeId> members = mapping::ReadIds<KeyframeId>(r);
    g.members.insert(members.begin(), members.end());
    g.count = r->Pod<int>();
  }
}

void LoopCloser::SaveState(core::BinaryWriter* w) const {
  w->Pod(kLoopTag);
  database_.Save(w);
  consistency_.Save(w);
  w->Size(indexed_.size());
  for (const KeyframeId kf : SortedKeys(indexed_)) {
    const Indexed& ix = indexed_.at(kf);
    mapping::WriteId(w, kf);
    WriteBow(w, ix.bow);
    w->Size(ix.features.size());
    for (const auto& [node, features] : ix.features) {
      w->Pod(node);
      w->PodVector(features);
    }
  }
  mapping::WriteIds(w, std::vector<KeyframeId>(recent_.begin(), recent_.end()));
  w->Pod(since_last_loop_);
  w->Pod(loops_detected_);
  w->Pod(loops_closed_);
  w->Pod(total_time_s_);
  std::vector<KeyframeId> starts;
  std::vector<std::uint8_t> merged;
  for (const auto& [first, m] : segment_starts_) {
    starts.push_back(first);
    merged.push_back(m ? 1 : 0);
  }
  mapping::WriteIds(w, starts);
  w->PodVector(merged);
  w->Pod(segments_merged_);
}

void LoopCloser::LoadState(core::BinaryReader* r) {
  if (r->Pod<std::uint32_t>() != kLoopTag) r->Fail("corrupt: no loop-closer record here");
  database_.Load(r);
  consistency_.Load(r);
  indexed_.clear();
  const size_t n = r->Size(sizeof(KeyframeId::value_type));
  for (size_t i = 0; i < n; ++i) {
    const KeyframeId kf = mapping::ReadId<KeyframeId>(r);
    Indexed ix;
    ix.bow = ReadBow(r);
    const size_t nodes = r->Size(sizeof(NodeId) + sizeof(std::uint64_t));
    for (size_t k = 0; k < nodes; ++k) {
      const NodeId node = r->Pod<NodeId>();
      ix.features[node] = r->PodVector<int>();
    }
    if (!indexed_.emplace(kf, std::move(ix)).second) r->Fail("corrupt loop state: keyframe indexed twice");
  }
  const std::vector<KeyframeId> recent = mapping::ReadIds<KeyframeId>(r);
  recent_.assign(recent.begin(), recent.end());
  since_last_loop_ = r->Pod<int>();
  loops_detected_ = r->Pod<int>();
  loops_closed_ = r->Pod<int>();
  total_time_s_ = r->Pod<double>();
  const std::vector<KeyframeId> starts = mapping::ReadIds<KeyframeId>(r);
  const std::vector<std::uint8_t> merged = r->PodVector<std::uint8_t>();
  if (merged.size() != starts.size()) r->Fail("corrupt: segment starts and merged flags differ in count");
  segment_starts_.clear();
  for (size_t k = 0; k < starts.size(); ++k) segment_starts_.emplace_back(starts[k], merged[k] != 0);
  segments_merged_ = r->Pod<int>();
}

}  // namespace hdpv::loop
