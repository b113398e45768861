#include <unistd.h>

#include <filesystem>
#include <stdexcept>
#include <string>

#include "fuzz_target.h"

namespace metabeam::fuzz {

ScratchFile::ScratchFile(const std::string& suffix) {
  const std::filesystem::path dir = std::filesystem::is_directory("/dev/shm")
                                        ? std::filesystem::path("/dev/shm")
                                        : std::filesystem::temp_directory_path();
  path_ = (dir / ("metabeam-fuzz-" + std::to_string(::getpid()) + suffix)).string();
}

ScratchFile::~ScratchFile() {
  if (file_ != nullptr) std::fclose(file_);
  std::remove(path_.c_str());
}

void ScratchFile::Write(const void* data, size_t size) {
  // The file stays open: truncating it costs less than an open and a close per input.
  if (file_ == nullptr) file_ = std::fopen(path_.c_str(), "wb");
  if (file_ == nullptr || ::ftruncate(::fileno(file_), 0) != 0) {
    throw std::logic_error("cannot write the scratch file " + path_);
  }
  std::rewind(file_);
  Append(data, size);
}

void ScratchFile::Append(const void* data, size_t size) {
  if (size > 0 && std::fwrite(data, 1, size, file_) != size) {
    throw std::logic_error("cannot write the scratch file " + path_);
  }
  std::fflush(file_);
}

}  // namespace metabeam::fuzz

// LeakSanitizer's suppressions for every fuzz target and replay (this file is linked into each).
//
// HDF5 1.10.8 (Debian 12) loses the memory of an object header it fails to decode: its metadata
// cache allocates the header's chunk and, when the header is corrupted, returns the error
// without freeing it (56 bytes per chunk). Any reader of a corrupted v7.3 file through HDF5 meets
// it: metabeam's check of the file before matio (src/io/mat73_check.cc) and matio itself. HDF5 is
// built without frame pointers, so the fast unwinder's stack of such a leak ends at the first
// HDF5 frame and the suppression can only name the library. metabeam's own HDF5 handles are
// closed on every path by their owners in mat73_check.cc.
extern "C" const char* __lsan_default_suppressions() { return "leak:libhdf5_serial.so\n"; }
