// The MAT reader (io::ReadFrfMat and io::DescribeFrfMat) on MAT v7.3 files: the input is the
// HDF5 part of the file, from byte 512 on; the target puts a fixed v7.3 header (116 bytes of
// text, the subsystem offset, version 0x0200, "IM") and the zeros of the 512-byte user block in
// front of it, so that every input reaches the HDF5 path instead of the header check.

#include <array>
#include <cstring>

#include "fuzz_target.h"
#include "metabeam/io/frf_mat.h"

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

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::array<unsigned char, kUserBlockBytes> header = V73Header();
  static metabeam::fuzz::ScratchFile file(".mat");
  file.Write(header.data(), header.size());
  file.Append(data, size);
  metabeam::fuzz::ExpectParsedOrRefused([&] { (void)metabeam::io::ReadFrfMat(file.path()); });
  metabeam::fuzz::ExpectParsedOrRefused([&] { (void)metabeam::io::DescribeFrfMat(file.path()); });
  return 0;
}
