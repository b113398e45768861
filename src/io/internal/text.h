#pragma once
// Text helpers shared by the file readers: trimming, and input text made safe to show in an
// error message or a listing.
//
// Blanks are space, tab, CR, VT and FF: every character that shows as empty space within one
// line. LF is not among them, because every reader splits its input into lines first; a CR
// left over from CRLF line ends or a stray form feed is thus trimmed like a space.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace metabeam::io::internal {

// The blanks, for std::string_view::find_first_of and the like.
inline constexpr std::string_view kBlanks = " \t\r\v\f";

// Whether `c` is a blank (space, tab, CR, VT or FF).
bool IsBlank(char c);

// `s` without leading and trailing blanks.
std::string_view Trim(std::string_view s);
// `s` without trailing blanks.
std::string_view TrimRight(std::string_view s);

// The length of the well-formed UTF-8 sequence at s[i] (1…4), storing its code point in `*cp`,
// or 0 if the bytes there are not one: a stray continuation byte, a sequence cut short, an
// overlong encoding, a surrogate or a code point above U+10FFFF. `i` must be < s.size().
size_t DecodeUtf8(std::string_view s, size_t i, uint32_t* cp);

// `s` as it may be shown in a message: well-formed UTF-8 sequences are kept as they are, while
// control characters (U+0000–U+001F, U+007F and U+0080–U+009F, which a terminal may act on) and
// bytes that are not well-formed UTF-8 are written as \xNN, one per byte. Input files may hold
// anything, and an embedded NUL or escape sequence would cut a message short or garble the
// terminal. After `max_bytes` bytes of `s` (never inside a character) the rest is replaced by
// "…".
std::string Printable(std::string_view s, size_t max_bytes = std::string_view::npos);

// A short excerpt of input text for a message: Printable(s, 60).
std::string Shown(std::string_view s);

}  // namespace metabeam::io::internal
