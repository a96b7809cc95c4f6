#include "hdpv/core/data_dir.h"

#include <cstdlib>
#include <system_error>

#ifndef HDPV_SOURCE_DATA_DIR
#define HDPV_SOURCE_DATA_DIR "data"
#endif

namespace hdpv::core {

namespace fs = std::filesystem;

fs::path DataDir() {
  if (const char* env = std::getenv("HDPV_DATA_DIR"); env && *env) return fs::path(env);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share" / "hdpv";
    if (fs::is_directory(installed, ec)) return installed;
  }
  return fs::path(HDPV_SOURCE_DATA_DIR);
}

fs::path ResolveDataPath(const std::string& path) {
  const fs::path p(path);
  std::error_code ec;
  if (p.empty() || p.is_absolute() || fs::exists(p, ec)) return p;
  fs::path rel;
  auto it = p.begin();
  if (it != p.end() && *it == "data") ++it;
  for (; it != p.end(); ++it) rel /= *it;
  const fs::path in_data = DataDir() / rel;
  return fs::exists(in_data, ec) ? in_data : p;
}

}  // namespace hdpv::core
