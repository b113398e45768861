// The UFF reader (io::ParseUff58, the in-memory entry point of io::ReadUff58) on arbitrary
// bytes, seeded with binary datasets 58b; a file that parses is then described (convert --info)
// and, if its records form one, assembled into an FRF matrix, as `metabeam convert` does.

#include <string>

#include "fuzz_target.h"
#include "metabeam/io/uff58.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  metabeam::fuzz::ExpectParsedOrRefused([&] {
    const metabeam::io::Uff58File file = metabeam::io::ParseUff58(bytes, "fuzz/uff58b.uff");
    (void)metabeam::io::DescribeUff58(file);
    (void)metabeam::io::AssembleFrfMatrix(file.records, "fuzz/uff58b.uff");
  });
  return 0;
}
