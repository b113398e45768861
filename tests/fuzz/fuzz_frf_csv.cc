// The FRF CSV parser (io::ParseFrfCsv) on arbitrary text.

#include <string>

#include "fuzz_target.h"
#include "metabeam/io/frf_csv.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  metabeam::fuzz::ExpectParsedOrRefused(
      [&] { (void)metabeam::io::ParseFrfCsv(text, "fuzz/frf.csv"); });
  return 0;
}
