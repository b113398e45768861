// Reading UFF datasets 58 and 58b: the lexer (lines, columns, Fortran numbers), the header
// records, the ASCII and binary data, and the datasets of other numbers passed over.

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "io/internal/text.h"
#include "io/internal/uff58_format.h"
#include "metabeam/io/input.h"
#include "metabeam/io/uff58.h"

namespace metabeam::io {
namespace {

using internal::IsBlank;
using internal::kBlanks;
using internal::ParseReal;
using internal::Quoted;
using internal::Trim;
using internal::TrimRight;
using internal::ValuesPerPoint;

bool IsDelimiter(std::string_view line) { return Trim(line) == "-1"; }

// Parses all of `s` as an integer of at most 18 digits (so that it fits int64_t); blank is 0,
// as Fortran reads a blank I field.
bool ParseInteger(std::string_view s, int64_t& out) {
  s = Trim(s);
  out = 0;
  if (s.empty()) return true;
  bool negative = false;
  if (s.front() == '+' || s.front() == '-') {
    negative = s.front() == '-';
    s.remove_prefix(1);
  }
  if (s.empty() || s.size() > 18) return false;
  int64_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
  }
  out = negative ? -v : v;
  return true;
}

// Columns first…first+width−1 (1-based) of a line, clipped to the line.
std::string_view Columns(std::string_view line, size_t first, size_t width) {
  if (first - 1 >= line.size()) return {};
  return line.substr(first - 1, width);
}

// One line of the input: its text without LF or CRLF, and its 1-based number.
struct Line {
  std::string_view text;
  int64_t number = 0;
};

// Reads the input line by line, or by byte count for binary data, keeping the line number of
// the next byte so that messages after binary data still name the line an editor shows.
class Cursor {
 public:
  explicit Cursor(std::string_view data) : data_(data) {}

  bool AtEnd() const { return pos_ >= data_.size(); }
  size_t pos() const { return pos_; }
  int64_t line() const { return line_; }
  size_t remaining() const { return data_.size() - pos_; }
  char Peek() const { return data_[pos_]; }

  std::optional<Line> NextLine() {
    if (AtEnd()) return std::nullopt;
    const size_t end = data_.find('\n', pos_);
    Line l;
    l.number = line_;
    if (end == std::string_view::npos) {
      l.text = data_.substr(pos_);
      pos_ = data_.size();
    } else {
      l.text = data_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++line_;
    }
    if (!l.text.empty() && l.text.back() == '\r') l.text.remove_suffix(1);
    return l;
  }

  std::string_view Take(size_t n) {
    const std::string_view s = data_.substr(pos_, n);
    pos_ += s.size();
    line_ += std::count(s.begin(), s.end(), '\n');
    return s;
  }

 private:
  std::string_view data_;
  size_t pos_ = 0;
  int64_t line_ = 1;
};

[[noreturn]] void Fail(const std::string& what, const std::string& where) {
  throw std::invalid_argument(fmt::format("ParseUff58(): {} ({}).", what, where));
}

// Where a dataset is, for messages: the source, the dataset's line, and the line or byte
// offset at hand.
struct Place {
  const std::string& source;
  int64_t dataset_line = 0;
  bool binary = false;

  std::string At(int64_t line) const {
    return fmt::format("file {}, dataset {} at line {}, line {}", source, Name(), dataset_line,
                       line);
  }
  std::string AtByte(size_t offset) const {
    return fmt::format("file {}, dataset {} at line {}, byte offset {}", source, Name(),
                       dataset_line, offset);
  }
  std::string AtLineColumns(int64_t line, size_t first, size_t width) const {
    return fmt::format("{}, columns {}-{}", At(line), first, first + width - 1);
  }
  const char* Name() const { return binary ? "58b" : "58"; }
};

// A fixed-column numeric field of a header record.
struct NumericField {
  size_t first;  // 1-based column
  size_t width;
  bool real;
  const char* name;
};

// The fields of an all-numeric record read by column; if a field is malformed, the record
// split at blanks when that gives as many numbers as there are fields, because some writers
// do not keep the columns; else an error naming the first malformed column field.
// `column_offset` is the number of columns of the source line before `line` and
// `field_offset` the number of fields before the first of `fields`, for messages.
std::vector<double> NumericRecord(const Line& line, const char* record,
                                  const std::vector<NumericField>& fields, const Place& place,
                                  size_t column_offset = 0, size_t field_offset = 0) {
  std::vector<double> values(fields.size(), 0.0);
  size_t bad = fields.size();
  for (size_t i = 0; i < fields.size() && bad == fields.size(); ++i) {
    const std::string_view text = Trim(Columns(line.text, fields[i].first, fields[i].width));
    if (fields[i].real) {
      double v = 0.0;
      if (text.empty()) {
        values[i] = 0.0;
      } else if (text.find_first_of(kBlanks) == std::string_view::npos && ParseReal(text, v)) {
        values[i] = v;
      } else {
        bad = i;
      }
    } else {
      int64_t v = 0;
      if (ParseInteger(text, v)) {
        values[i] = static_cast<double>(v);
      } else {
        bad = i;
      }
    }
  }
  if (bad == fields.size()) return values;
  // Fallback: split at blanks.
  std::vector<double> split;
  std::string_view rest = line.text.substr(std::min(line.text.size(), fields[0].first - 1));
  bool ok = true;
  while (ok) {
    rest = Trim(rest);
    if (rest.empty()) break;
    const size_t end = std::min(rest.find_first_of(kBlanks), rest.size());
    const std::string_view token = rest.substr(0, end);
    rest.remove_prefix(end);
    if (split.size() >= fields.size()) {
      ok = false;
      break;
    }
    const NumericField& f = fields[split.size()];
    double v = 0.0;
    int64_t n = 0;
    if (f.real ? ParseReal(token, v) : ParseInteger(token, n)) {
      split.push_back(f.real ? v : static_cast<double>(n));
    } else {
      ok = false;
    }
  }
  if (ok && split.size() == fields.size()) return split;
  const NumericField& f = fields[bad];
  Fail(fmt::format("{} field {} ({}) must be {}; got {}", record, bad + 1 + field_offset, f.name,
                   f.real ? "a real number" : "an integer",
                   Quoted(Columns(line.text, f.first, f.width))),
       place.AtLineColumns(line.number, f.first + column_offset, f.width));
}

int IntField(const Line& line, size_t first, size_t width, const char* record, size_t field,
             const char* name, const Place& place) {
  int64_t v = 0;
  if (!ParseInteger(Columns(line.text, first, width), v)) {
    Fail(fmt::format("{} field {} ({}) must be an integer; got {}", record, field, name,
                     Quoted(Columns(line.text, first, width))),
         place.AtLineColumns(line.number, first, width));
  }
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) {
    Fail(fmt::format("{} field {} ({}) must fit a 32-bit integer; got {}", record, field, name, v),
         place.AtLineColumns(line.number, first, width));
  }
  return static_cast<int>(v);
}

std::string TextField(const Line& line, size_t first, size_t width) {
  return std::string(Trim(Columns(line.text, first, width)));
}

// Record 6: 2(I5,I10),2(1X,10A1,I10,I4).
void ParseRecord6(const Line& line, const Place& place, Uff58Record& r) {
  const char* rec = "record 6";
  r.function_type = IntField(line, 1, 5, rec, 1, "function type", place);
  r.function_id = IntField(line, 6, 10, rec, 2, "function id", place);
  r.version = IntField(line, 16, 5, rec, 3, "version number", place);
  r.load_case = IntField(line, 21, 10, rec, 4, "load case", place);
  r.response_entity = TextField(line, 32, 10);
  r.response_node = IntField(line, 42, 10, rec, 6, "response node", place);
  r.response_direction = IntField(line, 52, 4, rec, 7, "response direction", place);
  r.reference_entity = TextField(line, 57, 10);
  r.reference_node = IntField(line, 67, 10, rec, 9, "reference node", place);
  r.reference_direction = IntField(line, 77, 4, rec, 10, "reference direction", place);
}

// Records 8-11: I10,3I5,2(1X,20A1). The unit runs to the end of the line, which tolerates a
// label whose UTF-8 bytes pushed the unit right.
Uff58Record::Axis ParseAxis(const Line& line, int record, const Place& place) {
  const std::string rec = fmt::format("record {}", record);
  Uff58Record::Axis a;
  a.type = IntField(line, 1, 10, rec.c_str(), 1, "specific data type", place);
  a.length_exp = IntField(line, 11, 5, rec.c_str(), 2, "length unit exponent", place);
  a.force_exp = IntField(line, 16, 5, rec.c_str(), 3, "force unit exponent", place);
  a.temp_exp = IntField(line, 21, 5, rec.c_str(), 4, "temperature unit exponent", place);
  a.label = TextField(line, 26, 21);
  a.unit = line.text.size() > 46 ? std::string(Trim(line.text.substr(46))) : std::string();
  return a;
}

bool IsExponentLetter(char c) { return c == 'E' || c == 'e' || c == 'D' || c == 'd'; }

// The numbers of a data line split at blanks, each blank-free token split again before a sign
// that does not follow an exponent letter ("-1.4E-02-1.7E-02"). False if a piece is no number.
bool SplitAtBlanksAndSigns(std::string_view line, std::vector<double>& out) {
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && IsBlank(line[i])) ++i;
    if (i >= line.size()) break;
    size_t end = i;
    while (end < line.size() && !IsBlank(line[end])) ++end;
    const std::string_view token = line.substr(i, end - i);
    i = end;
    double v = 0.0;
    if (ParseReal(token, v)) {
      out.push_back(v);
      continue;
    }
    size_t start = 0;
    for (size_t k = 1; k <= token.size(); ++k) {
      if (k == token.size() ||
          ((token[k] == '-' || token[k] == '+') && !IsExponentLetter(token[k - 1]))) {
        if (!ParseReal(token.substr(start, k - start), v)) return false;
        out.push_back(v);
        start = k;
      }
    }
  }
  return true;
}

// The numbers of a data line read by column, the field widths repeating from the line start.
bool SplitAtColumns(std::string_view line, const std::vector<size_t>& widths,
                    std::vector<double>& out) {
  size_t pos = 0;
  for (size_t k = 0; pos < line.size(); ++k) {
    if (Trim(line.substr(pos)).empty()) break;
    const size_t w = widths[k % widths.size()];
    const std::string_view field = Trim(line.substr(pos, w));
    double v = 0.0;
    if (field.empty() || field.find_first_of(kBlanks) != std::string_view::npos ||
        !ParseReal(field, v)) {
      return false;
    }
    out.push_back(v);
    pos += w;
  }
  return true;
}

// Field widths of a record-12 line, from the line start.
std::vector<size_t> DataWidths(const Uff58Record& r) {
  if (!r.double_precision()) return {13};
  if (r.even) return {20};
  if (r.complex()) return {13, 20, 20};
  return {13, 20};
}

// Fills x and y from the values of record 12 in file order. Even records get x as well, so
// that callers never need to know how the abscissa was stored.
void Distribute(const std::vector<double>& v, int64_t n, Uff58Record& r) {
  const size_t points = static_cast<size_t>(n);
  r.x.resize(points);
  r.y.resize(points);
  const int per = ValuesPerPoint(r);
  for (size_t k = 0; k < points; ++k) {
    const double* p = v.data() + k * per;
    if (r.even) {
      r.x[k] = r.x_min + static_cast<double>(k) * r.dx;
    } else {
      r.x[k] = *p++;
    }
    r.y[k] = r.complex() ? std::complex<double>(p[0], p[1]) : std::complex<double>(p[0], 0.0);
  }
}

template <typename Unsigned>
Unsigned ByteSwap(Unsigned u) {
  Unsigned out = 0;
  for (size_t i = 0; i < sizeof(Unsigned); ++i) {
    out = static_cast<Unsigned>((out << 8) | (u & 0xff));
    u = static_cast<Unsigned>(u >> 8);
  }
  return out;
}

// Decodes `count` IEEE 754 values of 4 or 8 bytes in the given byte order.
void DecodeBinary(std::string_view bytes, size_t count, bool dbl, bool big_endian,
                  std::vector<double>& out) {
  const bool swap = big_endian != (std::endian::native == std::endian::big);
  out.resize(count);
  for (size_t k = 0; k < count; ++k) {
    if (dbl) {
      uint64_t u = 0;
      std::memcpy(&u, bytes.data() + 8 * k, 8);
      if (swap) u = ByteSwap(u);
      out[k] = std::bit_cast<double>(u);
    } else {
      uint32_t u = 0;
      std::memcpy(&u, bytes.data() + 4 * k, 4);
      if (swap) u = ByteSwap(u);
      out[k] = static_cast<double>(std::bit_cast<float>(u));
    }
  }
}

// The fields of a binary identifier line after the dataset number: I6,A1,I6,I6,I12,I12.
// Columns are counted from the character after the "b".
const std::vector<NumericField> kBinaryHeaderFields = {
    {1, 6, false, "byte ordering"},
    {7, 6, false, "floating-point format"},
    {13, 12, false, "number of ASCII lines"},
    {25, 12, false, "number of bytes of binary data"},
};

// Reads a dataset 58 or 58b after its identifier line.
Uff58Record ParseDataset58(Cursor& cur, const Line& id, bool binary, const std::string& source,
                           std::vector<std::string>& notes) {
  const Place place{source, id.number, binary};
  Uff58Record r;
  r.line = static_cast<int>(std::min<int64_t>(id.number, std::numeric_limits<int>::max()));
  r.binary = binary;

  bool big_endian = false;
  int64_t binary_bytes = 0;
  if (binary) {
    // The fields follow the "b" (column 7 when "58" is right-justified in I6, as the spec
    // has it); they are read relative to it, so that a left-justified "58b" reads as well.
    const size_t b = id.text.find_first_of("bB");
    const Line fields{id.text.substr(b + 1), id.number};
    const std::vector<double> h =
        NumericRecord(fields, "58b identifier line", kBinaryHeaderFields, place, b + 1, 2);
    const auto byte_order = static_cast<int64_t>(h[0]);
    const auto fp_format = static_cast<int64_t>(h[1]);
    const auto ascii_lines = static_cast<int64_t>(h[2]);
    binary_bytes = static_cast<int64_t>(h[3]);
    if (byte_order != 1 && byte_order != 2) {
      Fail(fmt::format("58b identifier line field 3 (byte ordering) must be 1 (little endian) or 2 "
                       "(big endian); got {}",
                       byte_order),
           place.At(id.number));
    }
    if (fp_format != 2) {
      Fail(fmt::format("58b identifier line field 4 (floating-point format) must be 2 (IEEE 754; 1 "
                       "VAX and 3 IBM are not read); got {}",
                       fp_format),
           place.At(id.number));
    }
    if (ascii_lines != 11) {
      Fail(fmt::format("58b identifier line field 5 (number of ASCII lines) must be 11; got {}",
                       ascii_lines),
           place.At(id.number));
    }
    if (binary_bytes < 0) {
      Fail(fmt::format("58b identifier line field 6 (number of bytes of binary data) must be >= 0; "
                       "got {}",
                       binary_bytes),
           place.At(id.number));
    }
    big_endian = byte_order == 2;
  }

  // Records 1-11.
  Line header[11];
  for (int k = 0; k < 11; ++k) {
    const std::optional<Line> l = cur.NextLine();
    if (!l) {
      Fail(fmt::format("the file ends inside the header: expected record {} of 11", k + 1),
           place.At(cur.line()));
    }
    if (IsDelimiter(l->text)) {
      Fail(fmt::format("the dataset closes with -1 where record {} of its 11 header records was "
                       "expected",
                       k + 1),
           place.At(l->number));
    }
    header[k] = *l;
  }
  r.id1 = std::string(TrimRight(header[0].text));
  r.id2 = std::string(TrimRight(header[1].text));
  r.id3 = std::string(TrimRight(header[2].text));
  r.id4 = std::string(TrimRight(header[3].text));
  r.id5 = std::string(TrimRight(header[4].text));
  ParseRecord6(header[5], place, r);

  // Record 7: 3I10,3E13.5.
  static const std::vector<NumericField> kRecord7 = {
      {1, 10, false, "ordinate data type"}, {11, 10, false, "number of points"},
      {21, 10, false, "abscissa spacing"},  {31, 13, true, "abscissa minimum"},
      {44, 13, true, "abscissa increment"}, {57, 13, true, "z-axis value"},
  };
  const std::vector<double> h7 = NumericRecord(header[6], "record 7", kRecord7, place);
  const auto ordinate_type = static_cast<int64_t>(h7[0]);
  const auto points = static_cast<int64_t>(h7[1]);
  const auto spacing = static_cast<int64_t>(h7[2]);
  if (ordinate_type != 2 && ordinate_type != 4 && ordinate_type != 5 && ordinate_type != 6) {
    Fail(fmt::format("record 7 field 1 (ordinate data type) must be 2 (real single), 4 (real "
                     "double), 5 (complex single) or 6 (complex double); got {}",
                     ordinate_type),
         place.AtLineColumns(header[6].number, 1, 10));
  }
  if (points < 0) {
    Fail(fmt::format("record 7 field 2 (number of points) must be >= 0; got {}", points),
         place.AtLineColumns(header[6].number, 11, 10));
  }
  if (spacing != 0 && spacing != 1) {
    Fail(fmt::format("record 7 field 3 (abscissa spacing) must be 0 (uneven) or 1 (even); got {}",
                     spacing),
         place.AtLineColumns(header[6].number, 21, 10));
  }
  r.ordinate_type = static_cast<int>(ordinate_type);
  r.even = spacing == 1;
  r.x_min = h7[3];
  r.dx = h7[4];
  r.z_axis = h7[5];
  r.abscissa = ParseAxis(header[7], 8, place);
  r.ordinate = ParseAxis(header[8], 9, place);
  r.denominator = ParseAxis(header[9], 10, place);
  r.z = ParseAxis(header[10], 11, place);

  const int per = ValuesPerPoint(r);
  std::vector<double> values;
  if (binary) {
    const size_t payload = cur.pos();
    const size_t size = r.double_precision() ? 8 : 4;
    const size_t point_bytes = size * static_cast<size_t>(per);
    // Checked against the bytes left before anything is multiplied or allocated.
    if (static_cast<uint64_t>(binary_bytes) > cur.remaining()) {
      Fail(fmt::format("the header announces {} bytes of binary data, but the file ends {} "
                       "bytes after the header",
                       binary_bytes, cur.remaining()),
           place.AtByte(payload));
    }
    if (static_cast<uint64_t>(points) > cur.remaining() / point_bytes ||
        static_cast<uint64_t>(points) * point_bytes != static_cast<uint64_t>(binary_bytes)) {
      Fail(fmt::format("record 7 announces {} points of {} bytes ({} {}), which do not make the "
                       "{} bytes of binary data the identifier line announces",
                       points, point_bytes, r.complex() ? "complex" : "real",
                       r.double_precision() ? "double" : "single", binary_bytes),
           place.AtByte(payload));
    }
    const std::string_view bytes = cur.Take(static_cast<size_t>(binary_bytes));
    DecodeBinary(bytes, static_cast<size_t>(points) * static_cast<size_t>(per),
                 r.double_precision(), big_endian, values);
    // The spec has the closing -1 right after the data; some writers put a line break first.
    size_t stray = 0;
    while (!cur.AtEnd() && (cur.Peek() == '\r' || cur.Peek() == '\n')) {
      cur.Take(1);
      ++stray;
    }
    if (stray > 0) {
      notes.push_back(fmt::format(
          "dataset 58b at line {}: {} stray line-break byte(s) before the closing -1 skipped.",
          id.number, stray));
    }
    const size_t close_offset = cur.pos();
    const std::optional<Line> close = cur.NextLine();
    if (!close) {
      notes.push_back(fmt::format(
          "dataset 58b at line {} is not closed by -1 before the end of the file.", id.number));
    } else if (!IsDelimiter(close->text)) {
      Fail(fmt::format("expected the -1 that closes the dataset right after its {} bytes of "
                       "binary data; got {}",
                       binary_bytes, Quoted(close->text)),
           place.AtByte(close_offset));
    }
  } else {
    const uint64_t count = static_cast<uint64_t>(points) * static_cast<uint64_t>(per);
    // Every value takes at least one byte, so this bounds the allocation by the input size.
    if (count > cur.remaining()) {
      Fail(fmt::format("record 7 announces {} points ({} values), more than the {} bytes left "
                       "in the file can hold",
                       points, count, cur.remaining()),
           place.AtLineColumns(header[6].number, 11, 10));
    }
    values.reserve(static_cast<size_t>(count));
    const std::vector<size_t> widths = DataWidths(r);
    std::vector<double> scratch;
    while (values.size() < count) {
      const std::optional<Line> l = cur.NextLine();
      if (!l) {
        Fail(fmt::format("the file ends after {} of the {} data values that {} points need",
                         values.size(), count, points),
             place.At(cur.line()));
      }
      if (IsDelimiter(l->text)) {
        Fail(fmt::format("the dataset closes with -1 after {} of the {} data values that {} "
                         "points need",
                         values.size(), count, points),
             place.At(l->number));
      }
      scratch.clear();
      if (!SplitAtBlanksAndSigns(l->text, scratch)) {
        scratch.clear();
        if (!SplitAtColumns(l->text, widths, scratch)) {
          Fail(fmt::format("record 12 must hold numbers (fields of {} columns); got {}",
                           widths.size() == 1 ? fmt::format("{}", widths[0])
                                              : fmt::format("{}", fmt::join(widths, ", ")),
                           Quoted(l->text)),
               place.At(l->number));
        }
      }
      if (values.size() + scratch.size() > count) {
        Fail(
            fmt::format("record 12 has more values than the {} that {} points need", count, points),
            place.At(l->number));
      }
      values.insert(values.end(), scratch.begin(), scratch.end());
    }
    while (true) {
      const std::optional<Line> l = cur.NextLine();
      if (!l) {
        notes.push_back(fmt::format(
            "dataset 58 at line {} is not closed by -1 before the end of the file.", id.number));
        break;
      }
      if (Trim(l->text).empty()) continue;
      if (IsDelimiter(l->text)) break;
      Fail(fmt::format("expected the -1 that closes the dataset after its {} data values; got {}",
                       count, Quoted(l->text)),
           place.At(l->number));
    }
  }
  Distribute(values, points, r);
  return r;
}

// Passes over a dataset of another number up to its closing -1; binary datasets by their
// announced byte count when their identifier line gives one that fits the input.
void SkipDataset(Cursor& cur, const Line& id, int64_t number, bool binary,
                 std::vector<std::string>& notes) {
  notes.push_back(
      fmt::format("dataset {}{} at line {} skipped.", number, binary ? "b" : "", id.number));
  if (binary) {
    int64_t lines = 0, bytes = 0;
    const std::string_view fields = id.text.substr(id.text.find_first_of("bB") + 1);
    if (ParseInteger(Columns(fields, 13, 12), lines) &&
        ParseInteger(Columns(fields, 25, 12), bytes) && lines >= 0 && bytes >= 0) {
      for (int64_t k = 0; k < lines && !cur.AtEnd(); ++k) cur.NextLine();
      if (static_cast<uint64_t>(bytes) <= cur.remaining()) cur.Take(static_cast<size_t>(bytes));
    }
  }
  while (const std::optional<Line> l = cur.NextLine()) {
    if (IsDelimiter(l->text)) return;
  }
  notes.push_back(
      fmt::format("dataset {}{} at line {} is not closed by -1 before the end of the "
                  "file.",
                  number, binary ? "b" : "", id.number));
}

}  // namespace

Uff58File ReadUff58(const std::string& path) {
  std::string bytes;
  try {
    bytes = ReadFile(path, kMaxFrfFileBytes);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("ReadUff58(): {}", e.what()));
  }
  return ParseUff58(bytes, path);
}

Uff58File ParseUff58(const std::string& bytes, const std::string& source) {
  Uff58File file;
  Cursor cur(bytes);
  // A UTF-8 byte-order mark, which some Windows editors put first, is not part of the data.
  if (bytes.rfind("\xEF\xBB\xBF", 0) == 0) cur.Take(3);
  bool any = false;
  while (const std::optional<Line> open = cur.NextLine()) {
    if (Trim(open->text).empty()) continue;
    if (!IsDelimiter(open->text)) {
      Fail(fmt::format("expected the -1 in columns 1-6 that opens a dataset; got {}",
                       Quoted(open->text)),
           fmt::format("file {}, line {}", source, open->number));
    }
    // The identifier line; further -1 lines (empty datasets) and blank lines are passed over.
    std::optional<Line> id;
    do {
      id = cur.NextLine();
    } while (id && (IsDelimiter(id->text) || Trim(id->text).empty()));
    if (!id) {
      file.notes.push_back(fmt::format(
          "the -1 at line {} opens no dataset before the end of the file.", open->number));
      break;
    }
    const std::string_view t = id->text;
    size_t k = 0;
    while (k < t.size() && t[k] == ' ') ++k;
    const size_t digits_begin = k;
    while (k < t.size() && k - digits_begin < 9 && t[k] >= '0' && t[k] <= '9') ++k;
    int64_t number = 0;
    if (k == digits_begin || !ParseInteger(t.substr(digits_begin, k - digits_begin), number) ||
        (k < t.size() && !IsBlank(t[k]) && t[k] != 'b' && t[k] != 'B')) {
      Fail(fmt::format("expected a dataset number in columns 1-6 after the -1 at line {}; got {}",
                       open->number, Quoted(t)),
           fmt::format("file {}, line {}", source, id->number));
    }
    const bool binary = k < t.size() && (t[k] == 'b' || t[k] == 'B');
    any = true;
    if (number == 58) {
      file.records.push_back(ParseDataset58(cur, *id, binary, source, file.notes));
    } else {
      SkipDataset(cur, *id, number, binary, file.notes);
    }
  }
  if (!any) {
    Fail(
        "no UFF dataset found: a dataset starts with a line holding -1 in columns 1-6 and then "
        "a line with its number",
        fmt::format("file {}", source));
  }
  return file;
}

}  // namespace metabeam::io
