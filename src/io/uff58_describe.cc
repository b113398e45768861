// The names of the UFF function types and the listing of a file's datasets.

#include <fmt/format.h>

#include <iterator>
#include <string>
#include <string_view>

#include "io/internal/text.h"
#include "io/internal/uff58_format.h"
#include "metabeam/io/uff58.h"

namespace metabeam::io {
namespace {

using internal::DofLabel;
using internal::IsNone;
using internal::kUffShownBytes;
using internal::Quoted;

// Names of the function types 0…28 of record 6 field 1.
constexpr std::string_view kFunctionNames[] = {"general or unknown",
                                               "time response",
                                               "auto spectrum",
                                               "cross spectrum",
                                               "frequency response function",
                                               "transmissibility",
                                               "coherence",
                                               "auto correlation",
                                               "cross correlation",
                                               "power spectral density",
                                               "energy spectral density",
                                               "probability density function",
                                               "spectrum",
                                               "cumulative frequency distribution",
                                               "peaks valley",
                                               "stress/cycles",
                                               "strain/cycles",
                                               "orbit",
                                               "mode indicator function",
                                               "force pattern",
                                               "partial power",
                                               "partial coherence",
                                               "eigenvalue",
                                               "eigenvector",
                                               "shock response spectrum",
                                               "finite impulse response filter",
                                               "multiple coherence",
                                               "order function",
                                               "phase compensation"};

}  // namespace

namespace internal {

std::string DirectionLabel(int direction) {
  static const char* kAxes[] = {"X", "Y", "Z", "RX", "RY", "RZ"};
  if (direction == 0) return "S";
  const int a = direction < 0 ? -direction : direction;
  if (a >= 1 && a <= 6) return fmt::format("{}{}", direction < 0 ? '-' : '+', kAxes[a - 1]);
  return fmt::format("{}", direction);
}

std::string DofLabel(int node, int direction) {
  return fmt::format("{}:{}", node, DirectionLabel(direction));
}

}  // namespace internal

std::string_view Uff58FunctionName(int function_type) {
  constexpr int kCount = static_cast<int>(std::size(kFunctionNames));
  if (function_type < 0 || function_type >= kCount) return "unknown function type";
  return kFunctionNames[function_type];
}

std::string DescribeUff58(const Uff58File& f) {
  std::string out;
  for (size_t i = 0; i < f.records.size(); ++i) {
    const Uff58Record& r = f.records[i];
    const std::string xu =
        IsNone(r.abscissa.unit)
            ? std::string()
            : fmt::format(" {}", internal::Printable(r.abscissa.unit, kUffShownBytes));
    std::string spacing;
    if (r.y.empty()) {
      spacing = r.even ? "even" : "uneven";
    } else if (r.even) {
      spacing = fmt::format("even, x_min {:g}{}, dx {:g}{}", r.x_min, xu, r.dx, xu);
    } else {
      spacing = fmt::format("uneven, x {:g}…{:g}{}", r.x.front(), r.x.back(), xu);
    }
    std::string units =
        IsNone(r.ordinate.unit) ? "NONE" : internal::Printable(r.ordinate.unit, kUffShownBytes);
    if (!IsNone(r.denominator.unit)) {
      units += " / ";
      units += internal::Printable(r.denominator.unit, kUffShownBytes);
    }
    out += fmt::format(
        "{}: dataset {} at line {}: {} (type {}); response {} {}; reference {} {}; {} points; {}; "
        "{} {}; ordinate {}\n",
        i + 1, r.binary ? "58b" : "58", r.line, Uff58FunctionName(r.function_type), r.function_type,
        Quoted(r.response_entity), DofLabel(r.response_node, r.response_direction),
        Quoted(r.reference_entity), DofLabel(r.reference_node, r.reference_direction), r.y.size(),
        spacing, r.complex() ? "complex" : "real", r.double_precision() ? "double" : "single",
        units);
  }
  for (const std::string& note : f.notes) out += "note: " + note + "\n";
  return out;
}

}  // namespace metabeam::io
