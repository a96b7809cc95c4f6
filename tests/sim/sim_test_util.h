#pragma once
// Helpers shared by the sim tests: whole files and sorted folder listings,
// for byte-identity checks of generated sequences.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace hdpv::sim_test {

inline std::string ReadAll(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

// Regular files below root, relative to it, sorted.
inline std::vector<std::filesystem::path> ListFiles(const std::filesystem::path& root) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(root))
    if (e.is_regular_file()) files.push_back(std::filesystem::relative(e.path(), root));
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace hdpv::sim_test
