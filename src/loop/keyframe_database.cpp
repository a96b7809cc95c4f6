#include "hdpv/loop/keyframe_database.h"

#include <algorithm>
#include <cmath>

#include "hdpv/core/error.h"

namespace hdpv::loop {

KeyframeDatabase::KeyframeDatabase(KeyframeDatabaseOptions options) : options_(options) { options_.Check(); }

void KeyframeDatabase::Add(KeyframeId keyframe, const BowVector& bow) {
  HDPV_CHECK(keyframe.Valid(), "invalid keyframe id");
  HDPV_CHECK(!Contains(keyframe), "keyframe " << keyframe << " is already in the database");
  std::vector<WordId>& words = words_[keyframe];
  words.reserve(bow.size());
  for (const BowEntry& e : bow) {
    index_[e.word].push_back({keyframe, e.weight});
    words.push_back(e.word);
  }
}

void KeyframeDatabase::Erase(KeyframeId keyframe) {
  const auto it = words_.find(keyframe);
  if (it == words_.end()) return;
  for (const WordId word : it->second) {
    auto& list = index_[word];
    list.erase(
        std::remove_if(list.begin(), list.end(), [&](const Posting& p) { return p.keyframe == keyframe; }),
        list.end());
    if (list.empty()) index_.erase(word);
  }
  words_.erase(it);
}

std::vector<LoopCandidate> KeyframeDatabase::Query(const BowVector& bow,
                                                   const std::unordered_set<KeyframeId>& exclude,
                                                   double min_score) const {
  // The L1 score only needs the common words (see ScoreL1), so it is
  // accumulated straight from the inverted lists.
  struct Acc {
    double score = 0;
    int common = 0;
  };
  std::unordered_map<KeyframeId, Acc> acc;
  for (const BowEntry& e : bow) {
    const auto it = index_.find(e.word);
    if (it == index_.end()) continue;
    for (const Posting& p : it->second) {
      if (exclude.count(p.keyframe)) continue;
      Acc& a = acc[p.keyframe];
      a.score += 0.5 * (std::abs(e.weight) + std::abs(p.weight) - std::abs(e.weight - p.weight));
      ++a.common;
    }
  }
  int max_common = 0;
  for (const auto& [kf, a] : acc) max_common = std::max(max_common, a.common);
  const double min_common = options_.min_common_words_ratio * max_common;
  std::vector<LoopCandidate> out;
  for (const auto& [kf, a] : acc) {
    if (a.common < min_common || a.score < min_score) continue;
    out.push_back({kf, a.score, a.common});
  }
  std::sort(out.begin(), out.end(), [](const LoopCandidate& x, const LoopCandidate& y) {
    return x.score > y.score || (x.score == y.score && x.keyframe < y.keyframe);
  });
  if (static_cast<int>(out.size()) > options_.max_results) out.resize(options_.max_results);
  return out;
}

LoopConsistencyChecker::LoopConsistencyChecker(LoopConsistencyOptions options) : options_(options) {
  options_.Check();
}

std::vector<KeyframeId> LoopConsistencyChecker::Update(const std::vector<CandidateGroup>& groups) {
  std::vector<KeyframeId> accepted;
  std::vector<Group> current;
  std::vector<bool> continued(previous_.size(), false);
  for (const CandidateGroup& g : groups) {
    Group next;
    next.members.insert(g.members.begin(), g.members.end());
    next.members.insert(g.candidate);
    next.count = 1;
    for (size_t p = 0; p < previous_.size(); ++p) {
      const bool overlaps = std::any_of(next.members.begin(), next.members.end(),
                                        [&](KeyframeId k) { return previous_[p].members.count(k) > 0; });
      if (!overlaps) continue;
      // One previous group continues into at most one current group.
      if (continued[p]) continue;
      continued[p] = true;
      next.count = previous_[p].count + 1;
      break;
    }
    if (next.count >= options_.min_consecutive &&
        std::find(accepted.begin(), accepted.end(), g.candidate) == accepted.end()) {
      accepted.push_back(g.candidate);
    }
    current.push_back(std::move(next));
  }
  previous_ = std::move(current);
  return accepted;
}

}  // namespace hdpv::loop
