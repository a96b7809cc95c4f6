#include "hdpv/pipeline/checkpoint.h"

#include <cstring>
#include <sstream>

#include "hdpv/core/error.h"
#include "hdpv/core/fs.h"

namespace hdpv::pipeline {
namespace {

constexpr char kMagic[8] = {'H', 'D', 'P', 'V', 'C', 'K', 'P', 'T'};
// 2: no BoW copy per keyframe; 3: landmark descriptors by value; 4: loop graph
// sizes; 5: keyframe octaves, not keypoints; 6: float bearings and ranges, no uv;
// 7: keyframes culled; 8, 9: map segments; 10: moving-object counts (moving_gt);
// 11: the road's depth below the camera and landmarks found under it.
constexpr std::uint32_t kVersion = 13;
// Byte order and word size of the writer: raw doubles are only portable to
// the same kind of machine.
constexpr std::uint32_t kLayout = 0x01020304u ^ static_cast<std::uint32_t>(sizeof(void*) << 24);

}  // namespace

std::filesystem::path CheckpointDir(const std::filesystem::path& output_dir) {
  std::filesystem::path d = output_dir;
  while (!d.empty() && d.filename().empty()) d = d.parent_path();  // "runs/x/" -> "runs/x"
  return d.string() + ".checkpoint";
}

std::filesystem::path CheckpointFile(const std::filesystem::path& output_dir) {
  return CheckpointDir(output_dir) / "checkpoint.bin";
}

std::string DatasetFingerprint(const io::YutoDataset& dataset) {
  std::ostringstream s;
  s.precision(17);
  s << dataset.size() << " frames";
  if (dataset.size() > 0) {
    const std::vector<double> t = dataset.Timestamps();
    s << ", " << dataset.image_path(0).filename().string() << " at " << t.front() << " s to "
      << dataset.image_path(dataset.size() - 1).filename().string() << " at " << t.back() << " s";
  }
  return s.str();
}

size_t WriteCheckpoint(const std::filesystem::path& file, const CheckpointHeader& header,
                       const SlamSystem& slam) {
  core::MakeDirectories(file.parent_path(), "checkpoint folder");
  size_t bytes = 0;
  core::WriteFileAtomically(file, [&](std::ostream& o) {
    core::BinaryWriter w(&o);
    w.Bytes(kMagic, sizeof(kMagic));
    w.Pod(kVersion);
    w.Pod(kLayout);
    w.String(header.config_yaml);
    w.String(header.dataset);
    w.Size(header.next_frame);
    w.Pod(header.every);
    w.String(header.run_log);
    w.Size(header.bad_input.size());
    for (const io::SkippedInput& s : header.bad_input) {
      w.String(s.item);
      w.String(s.reason);
    }
    slam.SaveState(&w);
    w.Pod(w.checksum());
    bytes = w.size();
  });
  return bytes;
}

Checkpoint ReadCheckpoint(const std::filesystem::path& file) {
  core::RequireFile(file, "checkpoint");
  std::string bytes = core::ReadBinaryFile(file);
  const std::string name = file.string();
  if (bytes.size() < sizeof(kMagic) + 2 * sizeof(std::uint32_t) + sizeof(std::uint64_t) ||
      std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0)
    throw InputError(name + ": not an hdpv checkpoint");
  std::uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + bytes.size() - sizeof(stored), sizeof(stored));
  const size_t body = bytes.size() - sizeof(stored);
  Checkpoint c;
  c.file = file;
  c.state = core::BinaryReader(std::move(bytes), name);
  char magic[sizeof(kMagic)];
  c.state.Bytes(magic, sizeof(magic));
  const std::uint32_t version = c.state.Pod<std::uint32_t>();
  if (version != kVersion)
    throw InputError(name + ": checkpoint version " + std::to_string(version) + ", this hdpv_slam reads " +
                     std::to_string(kVersion));
  if (c.state.Pod<std::uint32_t>() != kLayout)
    throw InputError(name + ": written on a machine of another byte order or word size");
  // The checksum covers every byte before it; it is checked before any
  // field is trusted.
  if (core::Fnv1a64(c.state.data(), body) != stored)
    throw InputError(name + ": checksum mismatch (the file is truncated or damaged)");
  CheckpointHeader& h = c.header;
  h.config_yaml = c.state.String();
  h.dataset = c.state.String();
  h.next_frame = c.state.Size(0);
  h.every = c.state.Pod<int>();
  h.run_log = c.state.String();
  h.bad_input.resize(c.state.Size(2 * sizeof(std::uint64_t)));
  for (io::SkippedInput& s : h.bad_input) {
    s.item = c.state.String();
    s.reason = c.state.String();
  }
  return c;
}

void RestoreCheckpoint(Checkpoint* checkpoint, SlamSystem* slam) {
  core::BinaryReader& r = checkpoint->state;
  slam->LoadState(&r);
  if (r.remaining() != sizeof(std::uint64_t)) r.Fail("corrupt: bytes left after the SLAM state");
  if (slam->records().size() != checkpoint->header.next_frame)
    r.Fail("corrupt: " + std::to_string(slam->records().size()) + " frame records for " +
           std::to_string(checkpoint->header.next_frame) + " frames");
}

}  // namespace hdpv::pipeline
