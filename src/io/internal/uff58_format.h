#pragma once
// Pieces of the UFF dataset 58 format (metabeam/io/uff58.h) that its reader, its writer and the
// matrix assembly share: how numbers and text are spelled in it and how text is quoted in
// messages.

#include <fmt/format.h>

#include <charconv>
#include <cstddef>
#include <string>
#include <string_view>

#include "io/internal/text.h"
#include "metabeam/io/uff58.h"

namespace metabeam::io::internal {

// Text from a UFF file in messages and listings is cut after this many bytes.
inline constexpr size_t kUffShownBytes = 40;

// `s` in double quotes for a message, as Printable shows it.
inline std::string Quoted(std::string_view s) {
  return fmt::format("\"{}\"", Printable(s, kUffShownBytes));
}

// Whether a text field is unused: blank, "NONE" or "none".
inline bool IsNone(std::string_view s) {
  s = Trim(s);
  return s.empty() || s == "NONE" || s == "none";
}

// Parses all of `s` as a real number; Fortran `D` exponents and a leading `+` are accepted.
inline bool ParseReal(std::string_view s, double& out) {
  constexpr size_t kMaxChars = 64;
  if (!s.empty() && s.front() == '+') {
    s.remove_prefix(1);
    if (!s.empty() && (s.front() == '-' || s.front() == '+')) return false;
  }
  if (s.empty() || s.size() > kMaxChars) return false;
  char buf[kMaxChars];
  for (size_t i = 0; i < s.size(); ++i) buf[i] = (s[i] == 'D' || s[i] == 'd') ? 'E' : s[i];
  const auto [end, ec] = std::from_chars(buf, buf + s.size(), out);
  return ec == std::errc() && end == buf + s.size();
}

// The value E13.5 gives back for v.
inline double RoundE13(double v) {
  double out = v;
  const std::string s = fmt::format("{:.5E}", v);
  ParseReal(s, out);
  return out;
}

// Number of stored values per point: the abscissa for uneven spacing, and re, im for complex.
inline int ValuesPerPoint(const Uff58Record& r) { return (r.even ? 0 : 1) + (r.complex() ? 2 : 1); }

// "+X", "-RZ", "S" (scalar), or the number for a code outside ±1…6.
std::string DirectionLabel(int direction);
// "<node>:<direction label>", e.g. "101:+Z".
std::string DofLabel(int node, int direction);

}  // namespace metabeam::io::internal
