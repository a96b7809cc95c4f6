#pragma once
// Inverted index over keyframes' BoW vectors (word -> keyframes containing
// it, with their weights), queried for loop candidates.
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "hdpv/core/binary_io.h"
#include "hdpv/core/config.h"
#include "hdpv/core/ids.h"
#include "hdpv/loop/vocabulary.h"

namespace hdpv::loop {

struct KeyframeDatabaseOptions {
  int max_results = 10;                 // candidates returned by Query, best first
  double min_common_words_ratio = 0.8;  // keep keyframes sharing >= ratio * (most shared words), as ORB-SLAM
  template <class V>
  void VisitFields(V& v) {
    v.Field("max_results", max_results, "candidates returned by a query, best first");
    v.Field("min_common_words_ratio", min_common_words_ratio,
            "keep keyframes sharing at least this fraction of the best candidate's common words");
  }
  void Check() const {
    core::CheckOption(max_results > 0, "max_results", "must be > 0");
    core::CheckOption(min_common_words_ratio >= 0 && min_common_words_ratio <= 1,
                      "min_common_words_ratio", "must be in [0, 1]");
  }
};

struct LoopCandidate {
  KeyframeId keyframe;
  double score = 0;      // ScoreL1 with the query
  int common_words = 0;
};

class KeyframeDatabase {
 public:
  explicit KeyframeDatabase(KeyframeDatabaseOptions options = {});

  // ContractError when the keyframe is already present.
  void Add(KeyframeId keyframe, const BowVector& bow);
  // No-op when absent.
  void Erase(KeyframeId keyframe);
  bool Contains(KeyframeId keyframe) const { return words_.count(keyframe) > 0; }
  size_t size() const { return words_.size(); }

  // Keyframes sharing words with bow, not in exclude (the query itself, its
  // recent neighbours and covisible keyframes), with score >= min_score (e.g.
  // the lowest score between the query and its covisible keyframes). Best
  // first; equal scores by increasing id, so results are deterministic.
  std::vector<LoopCandidate> Query(const BowVector& bow,
                                   const std::unordered_set<KeyframeId>& exclude,
                                   double min_score = 0.0) const;

  // Exact state for checkpoints (src/loop/loop_state.cpp).
  void Save(core::BinaryWriter* w) const;
  void Load(core::BinaryReader* r);

 private:
  struct Posting {
    KeyframeId keyframe;
    double weight;
  };
  KeyframeDatabaseOptions options_;
  std::unordered_map<WordId, std::vector<Posting>> index_;
  // Each keyframe's words (for Erase); the weights live in the postings only.
  std::unordered_map<KeyframeId, std::vector<WordId>> words_;
};

struct LoopConsistencyOptions {
  int min_consecutive = 3;  // a loop needs candidate groups that overlap over this many consecutive queries
  template <class V>
  void VisitFields(V& v) {
    v.Field("min_consecutive", min_consecutive,
            "consecutive keyframes whose candidate groups must overlap before a loop is accepted");
  }
  void Check() const {
    core::CheckOption(min_consecutive >= 1, "min_consecutive", "must be >= 1");
  }
};

// A candidate and the keyframes around it (itself and its covisible
// neighbours, or its temporal neighbours when no covisibility is at hand).
struct CandidateGroup {
  KeyframeId candidate;
  std::vector<KeyframeId> members;
};

// ORB-SLAM's consistent groups, simplified: each candidate group of the
// current query is compared with the groups kept from the previous query; it
// inherits count + 1 from the first one it shares a keyframe with (else starts
// at 1). Candidates whose count is >= min_consecutive are returned (on every
// update while the chain lasts: the caller verifies them and resets after a
// closure). Groups not continued are forgotten, so a query without candidates
// resets everything.
class LoopConsistencyChecker {
 public:
  explicit LoopConsistencyChecker(LoopConsistencyOptions options = {});
  std::vector<KeyframeId> Update(const std::vector<CandidateGroup>& groups);
  void Reset() { previous_.clear(); }
  void Save(core::BinaryWriter* w) const;
  void Load(core::BinaryReader* r);

 private:
  struct Group {
    std::unordered_set<KeyframeId> members;
    int count = 0;
  };
  LoopConsistencyOptions options_;
  std::vector<Group> previous_;
};

}  // namespace hdpv::loop
