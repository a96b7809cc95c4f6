// GroundTruth_*.txt of a YUTO sequence: one header line, then 16 columns
//   ImNum Cam CamImNm Rotate Error GPSTime Index Filename East North Height
//   Omega Phi Kappa img_h img_w
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <sstream>

#include "hdpv/core/error.h"
#include "hdpv/core/fs.h"
#include "hdpv/io/yuto_dataset.h"

namespace hdpv::io {
namespace fs = std::filesystem;

namespace {

constexpr int kColumns = 16;
constexpr int kImNum = 0, kGpsTime = 5, kFilename = 7, kEast = 8, kOmega = 11, kImgH = 14, kImgW = 15;
const char* const kNames[kColumns] = {"ImNum", "Cam",      "CamImNm", "Rotate", "Error",  "GPSTime",
                                      "Index", "Filename", "East",    "North",  "Height", "Omega",
                                      "Phi",   "Kappa",    "img_h",   "img_w"};

bool ParseDouble(const std::string& s, double* out) {
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size() && std::isfinite(*out);
}

// Windows exports may carry a folder with backslashes; only the stem matters.
std::string StemOf(const std::string& filename) {
  const size_t slash = filename.find_last_of("/\\");
  std::string base = slash == std::string::npos ? filename : filename.substr(slash + 1);
  const size_t dot = base.find_last_of('.');
  return dot == std::string::npos || dot == 0 ? base : base.substr(0, dot);
}

// One row's tokens; InputError prefixed with `where` ("<file>:<line>: ").
GroundTruthRow ParseRow(const std::vector<std::string>& tok, const std::string& where) {
    if (static_cast<int>(tok.size()) != kColumns)
      throw InputError(where + "expected " + std::to_string(kColumns) + " columns, found " +
                       std::to_string(tok.size()));
    double v[kColumns] = {};
    for (int c :
         {kImNum, kGpsTime, kEast, kEast + 1, kEast + 2, kOmega, kOmega + 1, kOmega + 2, kImgH, kImgW}) {
      if (!ParseDouble(tok[c], &v[c]))
        throw InputError(where + "column " + std::to_string(c + 1) + " (" + kNames[c] +
                         ") is not a number: '" + tok[c] + "'");
    }
    for (int c : {kImNum, kImgH, kImgW}) {
      if (v[c] != std::floor(v[c]) || std::abs(v[c]) > 1e9)
        throw InputError(where + "column " + std::to_string(c + 1) + " (" + kNames[c] +
                         ") is not an integer: '" + tok[c] + "'");
    }
    GroundTruthRow r;
    r.im_num = static_cast<int>(v[kImNum]);
    r.gps_time_s = v[kGpsTime];
    r.stem = StemOf(tok[kFilename]);
    r.east_north_height = Eigen::Vector3d(v[kEast], v[kEast + 1], v[kEast + 2]);
    r.omega_deg = v[kOmega];
    r.phi_deg = v[kOmega + 1];
    r.kappa_deg = v[kOmega + 2];
    r.img_h = static_cast<int>(v[kImgH]);
    r.img_w = static_cast<int>(v[kImgW]);
    if (r.stem.empty()) throw InputError(where + "empty Filename");
    return r;
}

}  // namespace

std::vector<GroundTruthRow> ReadGroundTruth(const fs::path& file, std::vector<SkippedInput>* skipped) {
  if (!fs::is_regular_file(file)) throw InputError("ground-truth file not found: " + file.string());
  std::istringstream in(core::ReadTextFile(file));
  std::vector<GroundTruthRow> rows;
  std::string line;
  int line_no = 0;
  bool first = true;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::vector<std::string> tok;
    for (std::string t; ls >> t;) tok.push_back(t);
    if (tok.empty()) continue;
    double num = 0;
    if (first) {
      first = false;
      if (!ParseDouble(tok[0], &num)) continue;  // the header line
    }
    const std::string where = file.string() + ":" + std::to_string(line_no) + ": ";
    try {
      rows.push_back(ParseRow(tok, where));
    } catch (const InputError& e) {
      if (!skipped) throw;
      skipped->push_back({file.string() + ":" + std::to_string(line_no), e.what() + where.size()});
    }
  }
  if (rows.empty()) throw InputError(file.string() + ": no ground-truth rows");
  return rows;
}

void WriteGroundTruth(const fs::path& file, const std::vector<GroundTruthRow>& rows) {
  core::WriteFileAtomically(file, [&](std::ostream& out) {
    for (int c = 0; c < kColumns; ++c) out << (c ? " " : "") << kNames[c];
    out << "\n";
    for (const GroundTruthRow& r : rows) {
      // 17 significant digits: GPS seconds and UTM metres survive the round trip.
      out << std::setprecision(17) << r.im_num << " 0 0 0 0 " << r.gps_time_s << " " << r.im_num << " "
          << r.stem << ".tif " << r.east_north_height.x() << " " << r.east_north_height.y() << " "
          << r.east_north_height.z() << " " << r.omega_deg << " " << r.phi_deg << " " << r.kappa_deg << " "
          << r.img_h << " " << r.img_w << "\n";
    }
  });
}

}  // namespace hdpv::io
