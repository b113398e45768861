// The project TOML parser (io::ParseProject) on arbitrary text.

#include <string>

#include "fuzz_target.h"
#include "metabeam/io/project.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  metabeam::fuzz::ExpectParsedOrRefused(
      [&] { (void)metabeam::io::ParseProject(text, "fuzz/project.toml"); });
  return 0;
}
