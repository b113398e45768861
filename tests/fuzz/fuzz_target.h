#pragma once
// Shared by the fuzz targets: the libFuzzer entry point, the outcomes a parser may have, and the
// scratch file for the readers that take a path.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace metabeam::fuzz {

// Runs `parse` and accepts the two documented refusals: std::invalid_argument (bad input) and
// std::runtime_error (a computation that cannot produce a result). Any other exception escapes
// and is a finding, as are crashes, sanitizer reports, hangs and runaway memory.
template <typename Parse>
void ExpectParsedOrRefused(Parse&& parse) {
  try {
    parse();
  } catch (const std::invalid_argument&) {
  } catch (const std::runtime_error&) {
  }
}

// One fixed file per process under /dev/shm (memory-backed, so writing it costs no disk I/O),
// overwritten with every input and removed when the process ends normally.
class ScratchFile {
 public:
  explicit ScratchFile(const std::string& suffix);
  ~ScratchFile();
  ScratchFile(const ScratchFile&) = delete;
  ScratchFile& operator=(const ScratchFile&) = delete;

  // Replaces the file's content with `size` bytes at `data` (which may be null when size is 0).
  void Write(const void* data, size_t size);
  // Appends to what the last Write left.
  void Append(const void* data, size_t size);
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
};

}  // namespace metabeam::fuzz
