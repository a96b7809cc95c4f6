#pragma once
// Pieces shared by the project's RANSAC loops over minimal samples (Sim(3)
// from three 3D-3D pairs, P3P from three bearing-point pairs, the essential
// matrix from eight bearing pairs).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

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

// k distinct indices in [0, n), n >= k, drawn as DrawTriple draws three.
template <class Rng>
std::vector<std::size_t> DrawDistinct(Rng& rng, std::size_t n, std::size_t k) {
  std::vector<std::size_t> s(k);
  for (std::size_t i = 0; i < k; ++i) {
    const auto drawn = s.begin() + static_cast<std::ptrdiff_t>(i);
    do s[i] = static_cast<std::size_t>(rng() % static_cast<std::uint64_t>(n));
    while (std::find(s.begin(), drawn, s[i]) != drawn);
  }
  return s;
}

// Hypotheses needed, in all, to draw one all-inlier sample of sample_size,
// as TripleSamplesNeeded below for three.
inline int SamplesNeeded(int inliers, int n, int sample_size, double miss, int drawn, int max_iterations) {
  const double w = static_cast<double>(inliers) / static_cast<double>(n);
  double all_in = w;
  for (int i = 1; i < sample_size; ++i) all_in *= w;
  if (all_in >= 1.0) return drawn;
  if (all_in <= 0.0) return max_iterations;
  const double k = std::log(miss) / std::log(1.0 - all_in);
  return static_cast<int>(std::min<double>(max_iterations, std::max<double>(drawn, std::ceil(k))));
}

// Hypotheses needed, in all, to draw one all-inlier triple but for a
// chance of `miss` (1 - confidence) when the best hypothesis so far has
// `inliers` of n, and `drawn` have been drawn: at least drawn (stop now), at
// most max_iterations.
inline int TripleSamplesNeeded(int inliers, int n, double miss, int drawn, int max_iterations) {
  return SamplesNeeded(inliers, n, 3, miss, drawn, max_iterations);
}

}  // namespace hdpv::core
