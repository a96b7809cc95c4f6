#pragma once
// Exact binary state files (checkpoints): values are stored as their bytes,
// so a double read back is the double written, bit for bit. The reader
// checks every length against what is left, so a truncated or corrupt file
// is an InputError naming it, never a huge allocation or a crash. Files are
// only read on the machine kind that wrote them (no byte-order conversion):
// the header's layout tag refuses others.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <ostream>
#include <string>
#include <type_traits>
#include <vector>

namespace hdpv::core {

class BinaryWriter {
 public:
  BinaryWriter() = default;  // collects the bytes in data()
  // Streams the bytes to sink (a checkpoint is as large as the map: no
  // second copy in memory).
  explicit BinaryWriter(std::ostream* sink) : sink_(sink) {}

  void Bytes(const void* data, size_t n);
  template <class T>
  void Pod(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>, "Pod() needs a trivially copyable type");
    Bytes(&v, sizeof(T));
  }
  void Size(size_t n) { Pod(static_cast<std::uint64_t>(n)); }
  void Bool(bool b) { Pod(static_cast<std::uint8_t>(b ? 1 : 0)); }
  void String(const std::string& s);
  template <class T>
  void PodVector(const std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>, "PodVector() needs a trivially copyable type");
    Size(v.size());
    if (!v.empty()) Bytes(v.data(), v.size() * sizeof(T));
  }
  // A fixed-size Eigen matrix or vector (column-major coefficients).
  template <class Derived>
  void Matrix(const Eigen::MatrixBase<Derived>& m) {
    using S = typename Derived::Scalar;
    const Eigen::Matrix<S, Derived::RowsAtCompileTime, Derived::ColsAtCompileTime> copy = m;
    Bytes(copy.data(), sizeof(S) * copy.size());
  }
  void Quaternion(const Eigen::Quaterniond& q) { Matrix(q.coeffs()); }

  const std::string& data() const { return data_; }  // empty with a sink
  size_t size() const { return size_; }              // bytes written so far
  std::uint64_t checksum() const { return hash_; }   // Fnv1a64 of those bytes

 private:
  std::ostream* sink_ = nullptr;
  std::string data_;
  size_t size_ = 0;
  std::uint64_t hash_ = 14695981039346656037ull;
};

class BinaryReader {
 public:
  // source names the file in error messages.
  BinaryReader(std::string data, std::string source);

  void Bytes(void* out, size_t n);
  template <class T>
  T Pod() {
    static_assert(std::is_trivially_copyable_v<T>, "Pod() needs a trivially copyable type");
    T v;
    Bytes(&v, sizeof(T));
    return v;
  }
  // A count of elements of element_bytes each that must still fit in the file.
  size_t Size(size_t element_bytes = 1);
  bool Bool();
  std::string String();
  template <class T>
  std::vector<T> PodVector() {
    static_assert(std::is_trivially_copyable_v<T>, "PodVector() needs a trivially copyable type");
    std::vector<T> v(Size(sizeof(T)));
    if (!v.empty()) Bytes(v.data(), v.size() * sizeof(T));
    return v;
  }
  // An enum stored as one byte; a value past `last` fails as "corrupt <what>".
  template <class E>
  E Enum(E last, const std::string& what) {
    const std::uint8_t v = Pod<std::uint8_t>();
    if (v > static_cast<std::uint8_t>(last)) Fail("corrupt " + what);
    return static_cast<E>(v);
  }
  template <class M>
  M Matrix() {
    M m;
    Bytes(m.data(), sizeof(typename M::Scalar) * m.size());
    return m;
  }
  Eigen::Quaterniond Quaternion() {
    Eigen::Quaterniond q;
    q.coeffs() = Matrix<Eigen::Vector4d>();
    return q;
  }

  size_t remaining() const { return data_.size() - pos_; }
  const std::string& data() const { return data_; }
  size_t position() const { return pos_; }
  const std::string& source() const { return source_; }
  // InputError "<source>: <what> (at byte N)".
  [[noreturn]] void Fail(const std::string& what) const;

 private:
  std::string data_;
  std::string source_;
  size_t pos_ = 0;
};

// 64-bit FNV-1a of the bytes: the checkpoint's trailer, so a file cut short
// or altered is refused rather than half-restored.
std::uint64_t Fnv1a64(const std::string& bytes, size_t n);

// Reads a whole file as bytes; InputError naming it when it cannot be read.
std::string ReadBinaryFile(const std::filesystem::path& path);

}  // namespace hdpv::core
