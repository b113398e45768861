// Writing UFF datasets 58 in ASCII, in the spec's fixed-column formats.

#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/internal/uff58_format.h"
#include "metabeam/io/uff58.h"

namespace metabeam::io {
namespace {

using internal::Quoted;
using internal::ValuesPerPoint;

void CheckText(const std::string& s, size_t max, size_t record, const char* what) {
  if (s.size() > max) {
    throw std::invalid_argument(
        fmt::format("FormatUff58(): record {}: {} must be at most {} bytes; got {} ({}).", record,
                    what, max, s.size(), Quoted(s)));
  }
  if (s.find_first_of("\r\n") != std::string::npos) {
    throw std::invalid_argument(
        fmt::format("FormatUff58(): record {}: {} must not hold a line break; got {}.", record,
                    what, Quoted(s)));
  }
}

void CheckInt(int64_t v, int width, size_t record, const char* what) {
  int64_t hi = 1;
  for (int k = 0; k < width; ++k) hi *= 10;
  const int64_t lo = -(hi / 10) + 1;
  if (v < lo || v >= hi) {
    throw std::invalid_argument(
        fmt::format("FormatUff58(): record {}: {} must be in [{}, {}] to fit its I{} field; got "
                    "{}.",
                    record, what, lo, hi - 1, width, v));
  }
}

void CheckFinite(double v, size_t record, const char* what) {
  if (!std::isfinite(v)) {
    throw std::invalid_argument(fmt::format(
        "FormatUff58(): record {}: {} must be finite (UFF 58 has no spelling for it); got {}.",
        record, what, v));
  }
}

// Pads by bytes, as the format counts columns; fmt would count UTF-8 characters.
std::string Pad(const std::string& s, size_t width) {
  return s.size() >= width ? s : s + std::string(width - s.size(), ' ');
}

void AppendAxis(std::string& out, const Uff58Record::Axis& a) {
  out += fmt::format("{:10d}{:5d}{:5d}{:5d} {} {}\n", a.type, a.length_exp, a.force_exp, a.temp_exp,
                     Pad(a.label, 20), Pad(a.unit, 20));
}

void CheckAxis(const Uff58Record::Axis& a, size_t record, const char* which) {
  const std::string w(which);
  CheckInt(a.type, 10, record, (w + " specific data type").c_str());
  CheckInt(a.length_exp, 5, record, (w + " length exponent").c_str());
  CheckInt(a.force_exp, 5, record, (w + " force exponent").c_str());
  CheckInt(a.temp_exp, 5, record, (w + " temperature exponent").c_str());
  CheckText(a.label, 20, record, (w + " label").c_str());
  CheckText(a.unit, 20, record, (w + " unit").c_str());
}

// E13.5 and E20.12 with the field width; fmt writes 3-digit exponents where needed.
void AppendE13(std::string& out, double v) {
  fmt::format_to(std::back_inserter(out), "{:13.5E}", v);
}
void AppendE20(std::string& out, double v) {
  fmt::format_to(std::back_inserter(out), "{:20.12E}", v);
}

}  // namespace

std::string FormatUff58(const std::vector<Uff58Record>& records) {
  std::string out;
  for (size_t n = 0; n < records.size(); ++n) {
    const Uff58Record& r = records[n];
    const size_t i = n + 1;
    if (r.ordinate_type != 2 && r.ordinate_type != 4 && r.ordinate_type != 5 &&
        r.ordinate_type != 6) {
      throw std::invalid_argument(
          fmt::format("FormatUff58(): record {}: ordinate_type must be 2, 4, 5 or 6; got {}.", i,
                      r.ordinate_type));
    }
    if (!r.even && r.x.size() != r.y.size()) {
      throw std::invalid_argument(fmt::format(
          "FormatUff58(): record {}: an uneven record needs one x per y; got {} x and {} y.", i,
          r.x.size(), r.y.size()));
    }
    const std::string* ids[] = {&r.id1, &r.id2, &r.id3, &r.id4, &r.id5};
    for (int k = 0; k < 5; ++k) {
      CheckText(*ids[k], 80, i, fmt::format("id{}", k + 1).c_str());
    }
    CheckText(r.response_entity, 10, i, "response_entity");
    CheckText(r.reference_entity, 10, i, "reference_entity");
    CheckInt(r.function_type, 5, i, "function_type");
    CheckInt(r.function_id, 10, i, "function_id");
    CheckInt(r.version, 5, i, "version");
    CheckInt(r.load_case, 10, i, "load_case");
    CheckInt(r.response_node, 10, i, "response_node");
    CheckInt(r.response_direction, 4, i, "response_direction");
    CheckInt(r.reference_node, 10, i, "reference_node");
    CheckInt(r.reference_direction, 4, i, "reference_direction");
    CheckInt(static_cast<int64_t>(r.y.size()), 10, i, "the number of points");
    CheckFinite(r.x_min, i, "x_min");
    CheckFinite(r.dx, i, "dx");
    CheckFinite(r.z_axis, i, "z_axis");
    CheckAxis(r.abscissa, i, "abscissa");
    CheckAxis(r.ordinate, i, "ordinate");
    CheckAxis(r.denominator, i, "denominator");
    CheckAxis(r.z, i, "z axis");
    for (size_t k = 0; k < r.y.size(); ++k) {
      if (!r.even && !std::isfinite(r.x[k])) CheckFinite(r.x[k], i, "an abscissa value");
      if (!std::isfinite(r.y[k].real()) || !std::isfinite(r.y[k].imag())) {
        CheckFinite(std::isfinite(r.y[k].real()) ? r.y[k].imag() : r.y[k].real(), i,
                    "an ordinate value");
      }
      if (!r.complex() && r.y[k].imag() != 0.0) {
        throw std::invalid_argument(fmt::format(
            "FormatUff58(): record {}: ordinate type {} is real, but y[{}] = ({}, {}) has an "
            "imaginary part.",
            i, r.ordinate_type, k, r.y[k].real(), r.y[k].imag()));
      }
    }

    out += "    -1\n    58\n";
    for (const std::string* id : ids) out += *id + "\n";
    out += fmt::format("{:5d}{:10d}{:5d}{:10d} {}{:10d}{:4d} {}{:10d}{:4d}\n", r.function_type,
                       r.function_id, r.version, r.load_case, Pad(r.response_entity, 10),
                       r.response_node, r.response_direction, Pad(r.reference_entity, 10),
                       r.reference_node, r.reference_direction);
    out += fmt::format("{:10d}{:10d}{:10d}", r.ordinate_type, r.y.size(), r.even ? 1 : 0);
    AppendE13(out, r.x_min);
    AppendE13(out, r.dx);
    AppendE13(out, r.z_axis);
    out += "\n";
    AppendAxis(out, r.abscissa);
    AppendAxis(out, r.ordinate);
    AppendAxis(out, r.denominator);
    AppendAxis(out, r.z);

    // Record 12, a whole number of points per line as the spec lays them out.
    const bool dbl = r.double_precision();
    const int per = ValuesPerPoint(r);
    // Values per line: 6 in E13.5, 4 in E20.12, and 2(E13.5,E20.12) or E13.5,2E20.12 uneven.
    size_t points_per_line = static_cast<size_t>(6 / per);
    if (dbl) points_per_line = r.even ? static_cast<size_t>(4 / per) : (per == 2 ? 2 : 1);
    for (size_t k = 0; k < r.y.size(); ++k) {
      if (!r.even) AppendE13(out, r.x[k]);
      const auto value = dbl ? AppendE20 : AppendE13;
      value(out, r.y[k].real());
      if (r.complex()) value(out, r.y[k].imag());
      if ((k + 1) % points_per_line == 0 || k + 1 == r.y.size()) out += "\n";
    }
    out += "    -1\n";
  }
  return out;
}

}  // namespace metabeam::io
