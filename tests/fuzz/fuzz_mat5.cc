// The MAT reader (io::ReadFrfMat and io::DescribeFrfMat, which take a path) on arbitrary bytes,
// seeded with MAT v5 files (compressed and not): each input is written to the process's scratch
// file and read from there.

#include "fuzz_target.h"
#include "metabeam/io/frf_mat.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static metabeam::fuzz::ScratchFile file(".mat");
  file.Write(data, size);
  metabeam::fuzz::ExpectParsedOrRefused([&] { (void)metabeam::io::ReadFrfMat(file.path()); });
  metabeam::fuzz::ExpectParsedOrRefused([&] { (void)metabeam::io::DescribeFrfMat(file.path()); });
  return 0;
}
