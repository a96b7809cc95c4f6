#include "hdpv/io/trajectory.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <numeric>
#include <sstream>
#include <string>
#include <tuple>

#include "hdpv/core/error.h"
#include "hdpv/core/fs.h"

namespace hdpv::io {
namespace fs = std::filesystem;
namespace {

std::string Where(const fs::path& path, std::size_t line) {
  return path.string() + ":" + std::to_string(line);
}

// Splits on whitespace (TUM/KITTI files) and, for leniency with exported CSV-ish
// variants, on commas.
std::vector<std::string> Tokens(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (std::isspace(static_cast<unsigned char>(c)) || c == ',') {
      if (!cur.empty()) out.push_back(std::move(cur)), cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  if (!cur.empty()) out.push_back(std::move(cur));
  return out;
}

double ParseNumber(const std::string& token, const fs::path& path, std::size_t line) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(token.c_str(), &end);
  if (end == token.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v)) {
    throw InputError(Where(path, line) + ": not a finite number: '" + token + "'");
  }
  return v;
}

// Calls f(line_number, tokens) for each non-blank, non-comment line.
template <class F>
void ForEachDataLine(const fs::path& path, F&& f) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open trajectory file");
  std::string line;
  std::size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    f(number, Tokens(line));
  }
  if (in.bad()) throw InputError(path.string() + ": read error");
}

std::string FormatDouble(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, v);
  return buf;
}

}  // namespace

Trajectory ReadTumTrajectory(const fs::path& path) {
  Trajectory out;
  ForEachDataLine(path, [&](std::size_t line, const std::vector<std::string>& tok) {
    if (tok.size() != 8) {
      throw InputError(Where(path, line) + ": expected 8 values (t tx ty tz qx qy qz qw), got " +
                       std::to_string(tok.size()));
    }
    double v[8];
    for (int k = 0; k < 8; ++k) v[k] = ParseNumber(tok[k], path, line);
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);  // Eigen takes (w, x, y, z)
    if (q.norm() < 1e-9) throw InputError(Where(path, line) + ": zero quaternion");
    out.push_back({v[0], geometry::Rigid3d(q.normalized(), Eigen::Vector3d(v[1], v[2], v[3]))});
  });
  return out;
}

void WriteTumTrajectory(const fs::path& path, const Trajectory& trajectory) {
  core::WriteFileAtomically(path, [&](std::ostream& os) {
    os << "# timestamp tx ty tz qx qy qz qw\n";
    for (const StampedPose& p : trajectory) {
      const Eigen::Quaterniond q = p.world_from_cam.rotation.normalized();
      const Eigen::Vector3d& t = p.world_from_cam.translation;
      os << FormatDouble("%.9f", p.t);
      // 9 significant digits keep 0.1 mm below 100 km; UTM coordinates
      // (northings of millions of metres) get 4 decimals instead.
      for (double x : {t.x(), t.y(), t.z()}) os << ' ' << FormatDouble(std::abs(x) < 1e5 ? "%.9g" : "%.4f", x);
      for (double x : {q.x(), q.y(), q.z(), q.w()}) os << ' ' << FormatDouble("%.9g", x);
      os << '\n';
    }
  });
}

Trajectory ReadKittiTrajectory(const fs::path& poses_path, const fs::path& times_path) {
  Trajectory out;
  ForEachDataLine(poses_path, [&](std::size_t line, const std::vector<std::string>& tok) {
    if (tok.size() != 12) {
      throw InputError(Where(poses_path, line) + ": expected 12 values (3x4 row-major), got " +
                       std::to_string(tok.size()));
    }
    Eigen::Matrix<double, 3, 4> m;
    for (int k = 0; k < 12; ++k) m(k / 4, k % 4) = ParseNumber(tok[k], poses_path, line);
    if (std::abs(m.leftCols<3>().determinant()) < 1e-6) {
      throw InputError(Where(poses_path, line) + ": rotation block is singular");
    }
    out.push_back({static_cast<double>(out.size()), geometry::Rigid3d::FromMatrix3x4(m)});
  });
  if (times_path.empty()) return out;

  std::vector<double> times;
  std::size_t last_line = 0;
  ForEachDataLine(times_path, [&](std::size_t line, const std::vector<std::string>& tok) {
    if (tok.size() != 1) {
      throw InputError(Where(times_path, line) + ": expected 1 value (time), got " +
                       std::to_string(tok.size()));
    }
    times.push_back(ParseNumber(tok[0], times_path, line));
    last_line = line;
  });
  if (times.size() != out.size()) {
    throw InputError(times_path.string() + ": " + std::to_string(times.size()) +
                     " times for " + std::to_string(out.size()) + " poses in " +
                     poses_path.string() + (last_line ? "" : " (file has no data lines)"));
  }
  for (std::size_t i = 0; i < out.size(); ++i) out[i].t = times[i];
  return out;
}

void WriteKittiTrajectory(const fs::path& poses_path, const Trajectory& trajectory,
                          const fs::path& times_path) {
  core::WriteFileAtomically(poses_path, [&](std::ostream& os) {
    for (const StampedPose& p : trajectory) {
      const Eigen::Matrix<double, 3, 4> m = p.world_from_cam.Normalized().ToMatrix3x4();
      for (int k = 0; k < 12; ++k) {
        os << (k ? " " : "") << FormatDouble("%.9e", m(k / 4, k % 4));
      }
      os << '\n';
    }
  });
  if (times_path.empty()) return;
  core::WriteFileAtomically(times_path, [&](std::ostream& os) {
    for (const StampedPose& p : trajectory) os << FormatDouble("%.9f", p.t) << '\n';
  });
}

std::vector<std::pair<std::size_t, std::size_t>> AssociateByTime(
    const Trajectory& a, const Trajectory& b, const AssociationOptions& options) {
  options.Check();
  // b sorted by time so each a[i] finds its candidates by binary search instead
  // of the O(n m) scan of associate.py; the greedy choice below is the same.
  std::vector<std::size_t> order(b.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return b[x].t < b[y].t; });
  std::vector<double> tb(b.size());
  for (std::size_t k = 0; k < order.size(); ++k) tb[k] = b[order[k]].t + options.offset_s;

  std::vector<std::tuple<double, std::size_t, std::size_t>> candidates;
  for (std::size_t i = 0; i < a.size(); ++i) {
    auto it = std::lower_bound(tb.begin(), tb.end(), a[i].t - options.max_dt);
    for (; it != tb.end() && *it < a[i].t + options.max_dt; ++it) {
      const double d = std::abs(a[i].t - *it);
      if (d < options.max_dt) candidates.emplace_back(d, i, order[it - tb.begin()]);
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<char> used_a(a.size(), 0), used_b(b.size(), 0);
  std::vector<std::pair<std::size_t, std::size_t>> out;
  for (const auto& [d, i, j] : candidates) {
    if (used_a[i] || used_b[j]) continue;
    used_a[i] = used_b[j] = 1;
    out.emplace_back(i, j);
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace hdpv::io
