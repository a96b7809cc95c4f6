#pragma once
// Checkpoints of a long hdpv_slam run (--checkpoint-every N, --resume DIR):
// one file, <output>.checkpoint/checkpoint.bin, replaced atomically every N
// frames, holding the configuration, the run.log so far, the bad-input items
// and the SlamSystem's whole state, with a checksum trailer. A resumed run
// loads it and continues from the next frame to the same bytes as an
// uninterrupted one. The file is for the machine kind and build that wrote
// it (raw doubles); a mismatch of version, layout, configuration or dataset
// is refused with an InputError naming the file.
#include <filesystem>
#include <string>
#include <vector>

#include "hdpv/core/binary_io.h"
#include "hdpv/io/yuto_dataset.h"
#include "hdpv/pipeline/slam_system.h"

namespace hdpv::pipeline {

// <output_dir>.checkpoint (beside the output, so a removed staging folder keeps it).
std::filesystem::path CheckpointDir(const std::filesystem::path& output_dir);
std::filesystem::path CheckpointFile(const std::filesystem::path& output_dir);

// What identifies the recording: frame count, first and last image and times.
std::string DatasetFingerprint(const io::YutoDataset& dataset);

struct CheckpointHeader {
  std::string config_yaml;  // core::WriteOptions of the run's options
  std::string dataset;      // DatasetFingerprint
  size_t next_frame = 0;    // frames [0, next_frame) are in the state
  int every = 0;            // the run's --checkpoint-every
  std::string run_log;      // run.log up to here
  std::vector<io::SkippedInput> bad_input;
};

// Header, slam.SaveState, checksum: written through a temporary and renamed,
// so a kill at any moment leaves the previous checkpoint or this one.
// Returns the file's size in bytes.
size_t WriteCheckpoint(const std::filesystem::path& file, const CheckpointHeader& header,
                       const SlamSystem& slam);

struct Checkpoint {
  std::filesystem::path file;
  CheckpointHeader header;
  core::BinaryReader state{"", ""};  // positioned at the SlamSystem record
};

// Reads and verifies (magic, version, layout, checksum) the whole file.
Checkpoint ReadCheckpoint(const std::filesystem::path& file);

// Loads the state into slam (built with the checkpoint's options and mask);
// InputError when the record is corrupt or has bytes left over.
void RestoreCheckpoint(Checkpoint* checkpoint, SlamSystem* slam);

}  // namespace hdpv::pipeline
