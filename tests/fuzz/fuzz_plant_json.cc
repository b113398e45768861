// The plant JSON parser (io::ParsePlantJson) on arbitrary text.

#include <string>

#include "fuzz_target.h"
#include "metabeam/io/plant_json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  metabeam::fuzz::ExpectParsedOrRefused(
      [&] { (void)metabeam::io::ParsePlantJson(text, "fuzz/plant.json"); });
  return 0;
}
