#pragma once
// Pieces shared by the project's RANSAC loops over minimal triples (Sim(3)
// from three 3D-3D pairs, P3P from three bearing-point pairs).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace hdpv::core {

// Three distinct indices in [0, n), n >= 3, from the generator's raw output:
// std::uniform_int_distribution is not specified, so a modulo keeps the
// draw the same on every standard library.
template <class Rng>
std::array<std::size_t, 3> DrawTriple(Rng& rng, std::size_t n) {
  std::array<std::size_t, 3> s{};
  s[0] = static_cast<std::size_t>(rng() % static_cast<std::uint64_t>(n));
  do s[1] = static_cast<std::size_t>(rng() % static_cast<std::uint64_t>(n)); while (s[1] == s[0]);
  do s[2] = static_cast<std::size_t>(rng() % static_cast<std::uint64_t>(n)); while (s[2] == s[0] || s[2] == s[1]);
  return s;
}

// Hypotheses needed, in all, to draw one all-inlier triple but for a
// chance of `miss` (1 - confidence) when the best hypothesis so far has
// `inliers` of n, and `drawn` have been drawn: at least drawn (stop now), at
// most max_iterations.
inline int TripleSamplesNeeded(int inliers, int n, double miss, int drawn, int max_iterations) {
  const double w = static_cast<double>(inliers) / static_cast<double>(n);
  const double all_in = w * w * w;
  if (all_in >= 1.0) return drawn;
  if (all_in <= 0.0) return max_iterations;
  const double k = std::log(miss) / std::log(1.0 - all_in);
  return static_cast<int>(std::min<double>(max_iterations, std::max<double>(drawn, std::ceil(k))));
}

}  // namespace hdpv::core
