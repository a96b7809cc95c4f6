#include "hdpv/core/binary_io.h"

#include <cstring>
#include <fstream>
#include <iterator>

#include "hdpv/core/error.h"

namespace hdpv::core {

namespace {
constexpr std::uint64_t kFnvPrime = 1099511628211ull;
}  // namespace

void BinaryWriter::Bytes(const void* data, size_t n) {
  const auto* p = static_cast<const char*>(data);
  for (size_t i = 0; i < n; ++i) {
    hash_ ^= static_cast<unsigned char>(p[i]);
    hash_ *= kFnvPrime;
  }
  size_ += n;
  if (sink_) {
    sink_->write(p, static_cast<std::streamsize>(n));
  } else {
    data_.append(p, n);
  }
}

void BinaryWriter::String(const std::string& s) {
  Size(s.size());
  Bytes(s.data(), s.size());
}

BinaryReader::BinaryReader(std::string data, std::string source)
    : data_(std::move(data)), source_(std::move(source)) {}

void BinaryReader::Fail(const std::string& what) const {
  throw InputError(source_ + ": " + what + " (at byte " + std::to_string(pos_) + ")");
}

void BinaryReader::Bytes(void* out, size_t n) {
  if (n > remaining())
    Fail("truncated: " + std::to_string(n) + " bytes expected, " + std::to_string(remaining()) + " left");
  std::memcpy(out, data_.data() + pos_, n);
  pos_ += n;
}

size_t BinaryReader::Size(size_t element_bytes) {
  const std::uint64_t n = Pod<std::uint64_t>();
  if (element_bytes > 0 && n > remaining() / element_bytes)
    Fail("corrupt: a count of " + std::to_string(n) + " does not fit in the " + std::to_string(remaining()) +
         " bytes left");
  return static_cast<size_t>(n);
}

bool BinaryReader::Bool() {
  const std::uint8_t b = Pod<std::uint8_t>();
  if (b > 1) Fail("corrupt: a flag of value " + std::to_string(b));
  return b == 1;
}

std::string BinaryReader::String() {
  const size_t n = Size(1);
  std::string s(n, '\0');
  if (n > 0) Bytes(s.data(), n);
  return s;
}

std::uint64_t Fnv1a64(const std::string& bytes, size_t n) {
  std::uint64_t h = 14695981039346656037ull;
  for (size_t i = 0; i < n && i < bytes.size(); ++i) {
    h ^= static_cast<unsigned char>(bytes[i]);
    h *= kFnvPrime;
  }
  return h;
}

std::string ReadBinaryFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read " + path.string());
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError("cannot read " + path.string());
  return data;
}

}  // namespace hdpv::core
