#pragma once
// Where hdpv's data (network weights, vocabulary, calibration, textures) is
// found at run time, so every tool works from any working directory, in a
// build tree and after `cmake --install`.
#include <filesystem>
#include <string>

namespace hdpv::core {

// The data folder: $HDPV_DATA_DIR when set; else <executable>/../share/hdpv
// when it exists (an installed tree); else the source tree's data/ (a build
// tree, compile-time path).
std::filesystem::path DataDir();

// A data file named in a config: `path` itself when absolute or when it
// exists from the working directory; else the same name below DataDir(),
// with a leading "data/" dropped (the defaults name files in the source
// tree's data/). Returns `path` unchanged when neither exists, so the
// caller's error names what the user wrote.
std::filesystem::path ResolveDataPath(const std::string& path);

}  // namespace hdpv::core
