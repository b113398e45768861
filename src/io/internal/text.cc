#include "io/internal/text.h"

#include <fmt/format.h>

namespace metabeam::io::internal {

bool IsBlank(char c) { return kBlanks.find(c) != std::string_view::npos; }

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsBlank(s.front())) s.remove_prefix(1);
  return TrimRight(s);
}

std::string_view TrimRight(std::string_view s) {
  while (!s.empty() && IsBlank(s.back())) s.remove_suffix(1);
  return s;
}

size_t DecodeUtf8(std::string_view s, size_t i, uint32_t* cp) {
  const auto lead = static_cast<unsigned char>(s[i]);
  if (lead < 0x80) {
    *cp = lead;
    return 1;
  }
  const size_t len = (lead >> 5) == 0x6 ? 2 : (lead >> 4) == 0xE ? 3 : (lead >> 3) == 0x1E ? 4 : 0;
  if (len == 0 || len > s.size() - i) return 0;
  uint32_t v = lead & (0x7Fu >> len);
  for (size_t k = 1; k < len; ++k) {
    const auto c = static_cast<unsigned char>(s[i + k]);
    if ((c >> 6) != 0x2) return 0;
    v = (v << 6) | (c & 0x3Fu);
  }
  // The shortest encoding only, and only Unicode scalar values.
  const uint32_t min = len == 2 ? 0x80 : len == 3 ? 0x800 : 0x10000;
  if (v < min || v > 0x10FFFF || (v >= 0xD800 && v < 0xE000)) return 0;
  *cp = v;
  return len;
}

std::string Printable(std::string_view s, size_t max_bytes) {
  std::string out;
  size_t i = 0;
  while (i < s.size() && i < max_bytes) {
    uint32_t cp = 0;
    const size_t len = DecodeUtf8(s, i, &cp);
    const bool control = cp < 0x20 || (cp >= 0x7F && cp < 0xA0);
    if (len == 0 || control) {
      // Every byte of the character: a C1 control is two bytes.
      const size_t n = len == 0 ? 1 : len;
      for (size_t k = 0; k < n; ++k) {
        out += fmt::format("\\x{:02X}", static_cast<unsigned char>(s[i + k]));
      }
      i += n;
    } else {
      out.append(s.substr(i, len));
      i += len;
    }
  }
  if (i < s.size()) out += "…";
  return out;
}

std::string Shown(std::string_view s) { return Printable(s, 60); }

}  // namespace metabeam::io::internal
