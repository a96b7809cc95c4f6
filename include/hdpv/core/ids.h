#pragma once
// Typed ids: a KeyframeId cannot be passed where a LandmarkId is expected.
#include <cstdint>
#include <functional>
#include <limits>
#include <ostream>

namespace hdpv {

template <class Tag>
struct Id {
  using value_type = std::uint32_t;
  static constexpr value_type kInvalid = std::numeric_limits<value_type>::max();

  value_type value = kInvalid;

  constexpr Id() = default;
  constexpr explicit Id(value_type v) : value(v) {}
  constexpr bool Valid() const { return value != kInvalid; }
  friend constexpr bool operator==(Id a, Id b) { return a.value == b.value; }
  friend constexpr bool operator!=(Id a, Id b) { return a.value != b.value; }
  friend constexpr bool operator<(Id a, Id b) { return a.value < b.value; }
  friend std::ostream& operator<<(std::ostream& os, Id id) { return os << id.value; }
};

using FrameId = Id<struct FrameTag>;
using KeyframeId = Id<struct KeyframeTag>;
using LandmarkId = Id<struct LandmarkTag>;

// Hands out consecutive ids; owned by whoever owns the objects (no statics).
template <class IdT>
class IdGenerator {
 public:
  IdGenerator() = default;
  // Continues from next (a restored checkpoint).
  explicit IdGenerator(typename IdT::value_type next) : next_(next) {}
  IdT Next() { return IdT(next_++); }
  typename IdT::value_type Peek() const { return next_; }

 private:
  typename IdT::value_type next_ = 0;
};

}  // namespace hdpv

template <class Tag>
struct std::hash<hdpv::Id<Tag>> {
  std::size_t operator()(hdpv::Id<Tag> id) const noexcept {
    return std::hash<std::uint32_t>()(id.value);
  }
};
