#include "hdpv/depth/densifier_factory.h"

#include <algorithm>
#include <filesystem>

namespace hdpv::depth {

std::vector<std::string> DensifierNames() { return {"interp", "panodars"}; }

void DensifierOptions::Check() const {
  const auto names = DensifierNames();
  if (std::find(names.begin(), names.end(), method) == names.end()) {
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    throw core::OptionError("method", "unknown densifier '" + method + "' (known: " + list + ")");
  }
  core::CheckSection("interp", interp);
  core::CheckSection("panodars", panodars);
}

std::unique_ptr<Densifier> MakeDensifier(const DensifierOptions& options) {
  options.Check();
  if (options.method == "interp") return std::make_unique<InterpolationDensifier>(options.interp);
  if (options.method == "panodars") {
    PanoDarsOptions o = options.panodars;
    return std::make_unique<PanoDarsDensifier>(o);
  }
  throw core::OptionError("method", "no factory for densifier '" + options.method + "'");
}

}  // namespace hdpv::depth
