#include "hdpv/pipeline/run_output.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>

#include "hdpv/core/error.h"

namespace hdpv::pipeline {
namespace fs = std::filesystem;

namespace {

// "<dir>.partial-<pid>" folders of runs that were killed (SIGKILL, power
// loss): their process is gone, so nothing will finish or remove them.
void RemoveStaleStaging(const fs::path& dir) {
  const fs::path parent = dir.has_parent_path() ? dir.parent_path() : fs::path(".");
  const std::string prefix = dir.filename().string() + ".partial-";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(parent, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const std::string pid = name.substr(prefix.size());
    if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    if (::kill(static_cast<pid_t>(std::stol(pid)), 0) == 0 || errno != ESRCH) continue;  // still running
    fs::remove_all(e.path(), ec);
  }
}

}  // namespace

RunOutput::RunOutput(fs::path dir, bool overwrite) : dir_(std::move(dir)), overwrite_(overwrite) {
  std::error_code ec;
  if (fs::exists(dir_) && !fs::is_directory(dir_)) {
    throw InputError(dir_.string() + ": output path exists and is not a folder");
  }
  if (fs::is_directory(dir_) && !fs::is_empty(dir_) && !overwrite_) {
    throw InputError(dir_.string() + ": output folder exists and is not empty (use --overwrite)");
  }
  const fs::path parent = dir_.has_parent_path() ? dir_.parent_path() : fs::path(".");
  fs::create_directories(parent, ec);
  if (ec) throw InputError(parent.string() + ": cannot create folder: " + ec.message());
  RemoveStaleStaging(dir_);
  staging_ = dir_.string() + ".partial-" + std::to_string(::getpid());
  fs::remove_all(staging_, ec);
  fs::create_directories(staging_, ec);
  if (ec) throw InputError(staging_.string() + ": cannot create folder: " + ec.message());
}

RunOutput::~RunOutput() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

void RunOutput::Commit() {
  std::error_code ec;
  if (fs::exists(dir_)) {
    fs::remove_all(dir_, ec);
    if (ec) throw InputError(dir_.string() + ": cannot replace: " + ec.message());
  }
  fs::rename(staging_, dir_, ec);
  if (ec) throw InputError(dir_.string() + ": cannot move outputs into place: " + ec.message());
  committed_ = true;
}

}  // namespace hdpv::pipeline
