// The MAT reader (io::ReadFrfMat and io::DescribeFrfMat) on MAT v7.3 files: the input is the
// HDF5 part of the file, from byte 512 on; the target puts a fixed v7.3 header (116 bytes of
// text, the subsystem offset, version 0x0200, "IM") and the zeros of the 512-byte user block in
// front of it, so that every input reaches the HDF5 path instead of the header check. The
// public functions read v7.3 files in a child process; the target calls the reader in this
// process, so that the fuzzer sees (and is guided by) its coverage.

#include <array>
#include <cstring>

#include "fuzz_target.h"
#include "io/internal/mat5_check.h"

namespace {

constexpr size_t kUserBlockBytes = 512;

std::array<unsigned char, kUserBlockBytes> V73Header() {
  std::array<unsigned char, kUserBlockBytes> h{};
  const char text[] = "MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: fuzz HDF5 schema 1.00 .";
  std::memset(h.data(), ' ', 116);
  std::memcpy(h.data(), text, sizeof(text) - 1);
  h[124] = 0x00;  // version 0x0200, little-endian
  h[125] = 0x02;
  h[126] = 'I';
  h[127] = 'M';
  return h;
}

}  // namespace

// HDF5 1.10 sizes some allocations from header fields of the file before it checks them (see
// docs/fuzzing.md, "Findings"); outside the sanitizer an impossible size makes malloc return
// null and HDF5 report an error. AddressSanitizer aborts on such a size unless told to return
// null like malloc; ASAN_OPTIONS still overrides this default.
extern "C" const char* __asan_default_options() { return "allocator_may_return_null=1"; }

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::array<unsigned char, kUserBlockBytes> header = V73Header();
  static metabeam::fuzz::ScratchFile file(".mat");
  file.Write(header.data(), header.size());
  file.Append(data, size);
  metabeam::fuzz::ExpectParsedOrRefused(
      [&] { (void)metabeam::io::internal::ReadFrfMatInProcess(file.path()); });
  metabeam::fuzz::ExpectParsedOrRefused(
      [&] { (void)metabeam::io::internal::DescribeFrfMatInProcess(file.path()); });
  return 0;
}
