#include "metabeam/io/frf_csv.h"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <utility>
#include <vector>

#include "io/internal/text.h"
#include "metabeam/io/atomic_file.h"

namespace metabeam::io {

std::string FormatFrfCsv(const lti::FrequencyResponse& response) {
  const auto& outs = response.output_names();
  const auto& ins = response.input_names();
  std::string text = "f_hz";
  for (const auto& o : outs) {
    for (const auto& i : ins) text += fmt::format(",re({0}/{1}),im({0}/{1})", o, i);
  }
  text += '\n';
  const Eigen::VectorXd hz = response.grid().hz();
  for (int k = 0; k < response.num_frequencies(); ++k) {
    text += fmt::format("{:.17g}", hz(k));
    const auto G = response.Matrix(k);
    for (Eigen::Index r = 0; r < G.rows(); ++r) {
      for (Eigen::Index c = 0; c < G.cols(); ++c)
        text += fmt::format(",{:.17g},{:.17g}", G(r, c).real(), G(r, c).imag());
    }
    text += '\n';
  }
  return text;
}

namespace {

using internal::IsBlank;
using internal::Printable;
using internal::Shown;
using internal::Trim;

std::vector<std::string_view> Split(std::string_view s, char sep) {
  std::vector<std::string_view> parts;
  size_t start = 0;
  for (size_t i = 0; i <= s.size(); ++i) {
    if (i == s.size() || s[i] == sep) {
      parts.push_back(s.substr(start, i - start));
      start = i + 1;
    }
  }
  return parts;
}

bool NeedsEscape(unsigned char c) {
  return c == '%' || c == ' ' || c == '\t' || c == '=' || c == ',' || c < 0x20 || c == 0x7F;
}

std::string PercentEncode(const std::string& s) {
  std::string out;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (NeedsEscape(c)) {
      out += fmt::format("%{:02X}", c);
    } else {
      out += ch;
    }
  }
  return out;
}

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::optional<std::string> PercentDecode(std::string_view s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '%') {
      out += s[i];
      continue;
    }
    if (i + 2 >= s.size()) return std::nullopt;
    const int hi = HexDigit(s[i + 1]), lo = HexDigit(s[i + 2]);
    if (hi < 0 || lo < 0) return std::nullopt;
    out += static_cast<char>(hi * 16 + lo);
    i += 2;
  }
  return out;
}

// A whole field as a double (17 significant digits round-trip through from_chars exactly).
std::optional<double> ParseNumber(std::string_view s, bool* out_of_range) {
  *out_of_range = false;
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);  // from_chars takes no '+'
  if (s.empty()) return std::nullopt;
  double v = 0.0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec == std::errc::result_out_of_range) *out_of_range = true;
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return v;
}

std::optional<int> ParseInt(std::string_view s) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  int v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return v;
}

// "re(A/B)" → part 0, "im(A/B)" → part 1, with the text between the parentheses.
std::optional<std::pair<int, std::string_view>> SplitColumn(std::string_view h) {
  if (h.size() < 5 || h.back() != ')') return std::nullopt;
  const std::string_view head = h.substr(0, 3);
  if (head != "re(" && head != "im(") return std::nullopt;
  return std::make_pair(head == "re(" ? 0 : 1, h.substr(3, h.size() - 4));
}

int IndexOf(const std::vector<ChannelInfo>& channels, std::string_view name) {
  for (size_t c = 0; c < channels.size(); ++c) {
    if (channels[c].name == name) return static_cast<int>(c);
  }
  return -1;
}

// The (output, input) pairs that `inner` ("A/B") can name, splitting at each '/'.
std::vector<std::pair<int, int>> Matches(std::string_view inner,
                                         const std::vector<ChannelInfo>& outputs,
                                         const std::vector<ChannelInfo>& inputs) {
  std::vector<std::pair<int, int>> found;
  for (size_t slash = inner.find('/'); slash != std::string_view::npos;
       slash = inner.find('/', slash + 1)) {
    const int i = IndexOf(outputs, inner.substr(0, slash));
    const int j = IndexOf(inputs, inner.substr(slash + 1));
    if (i >= 0 && j >= 0) found.emplace_back(i, j);
  }
  return found;
}

class CsvParser {
 public:
  CsvParser(const std::string& text, const std::string& source) : source_(source) {
    std::string_view rest(text);
    if (rest.substr(0, 3) == "\xEF\xBB\xBF") rest.remove_prefix(3);  // a UTF-8 byte-order mark
    int number = 0;
    for (const std::string_view line : Split(rest, '\n')) {
      ++number;
      std::string_view l = line;
      if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
      lines_.emplace_back(number, l);
    }
  }

  FrfMatrix Parse() {
    size_t n = 0;
    // The comment header.
    for (; n < lines_.size(); ++n) {
      const auto [number, line] = lines_[n];
      const std::string_view t = Trim(line);
      if (t.empty()) continue;
      if (t.front() != '#') break;
      Comment(number, Trim(t.substr(1)));
    }
    if (declared_outputs_ != declared_inputs_) {
      Fail(last_channel_line_, 0,
           fmt::format("the comment header declares {} but no {}; declare both or neither",
                       declared_outputs_ ? "outputs" : "inputs",
                       declared_outputs_ ? "inputs" : "outputs"));
    }
    if (n == lines_.size()) {
      Fail(static_cast<int>(lines_.size()), 0,
           "there is no column header (f_hz,re(OUT/IN),im(OUT/IN),...)");
    }
    Columns(lines_[n].first, lines_[n].second);
    header_line_ = lines_[n].first;
    for (++n; n < lines_.size(); ++n) {
      const auto [number, line] = lines_[n];
      if (Trim(line).empty()) continue;
      Row(number, line);
    }
    if (f_hz_.empty()) Fail(header_line_, 0, "there are no data rows after the column header");
    return Build();
  }

 private:
  [[noreturn]] void Fail(int line, int column, const std::string& what) const {
    throw std::invalid_argument(Printable(
        column > 0 ? fmt::format("ParseFrfCsv(): {} ({}, line {}, column {}).", what, source_, line,
                                 column)
                   : fmt::format("ParseFrfCsv(): {} ({}, line {}).", what, source_, line)));
  }

  void Comment(int number, std::string_view c) {
    constexpr std::string_view kTag = "metabeam frf csv";
    if (c.substr(0, kTag.size()) == kTag) {
      if (Trim(c.substr(kTag.size())) != "v1") {
        Fail(number, 0,
             fmt::format("the format is '{}'; this reader knows 'metabeam frf csv v1'", Shown(c)));
      }
      return;
    }
    const size_t colon = c.find(':');
    if (colon == std::string_view::npos) return;  // a free comment
    const std::string_view key = Trim(c.substr(0, colon)), value = Trim(c.substr(colon + 1));
    if (key == "function") {
      try {
        // Shown() leaves every valid name as it is and keeps the message short otherwise.
        function_ = FunctionTypeFromString(Shown(value));
      } catch (const std::invalid_argument& e) {
        Fail(number, 0, e.what());
      }
    } else if (key == "output" || key == "input") {
      const bool out = key == "output";
      (out ? declared_outputs_ : declared_inputs_) = true;
      last_channel_line_ = number;
      (out ? outputs_ : inputs_).push_back(Channel(number, key, value));
      const auto& list = out ? outputs_ : inputs_;
      if (IndexOf(list, list.back().name) != static_cast<int>(list.size()) - 1) {
        Fail(number, 0, fmt::format("{} '{}' is declared twice", key, Shown(list.back().name)));
      }
    }
  }

  // `name=… node=… direction=… unit=…`
  ChannelInfo Channel(int number, std::string_view key, std::string_view value) const {
    ChannelInfo ch;
    bool seen[4] = {false, false, false, false};
    for (std::string_view token : Split(value, ' ')) {
      token = Trim(token);
      if (token.empty()) continue;
      const size_t eq = token.find('=');
      const std::string_view field = token.substr(0, eq);
      static constexpr std::string_view kFields[] = {"name", "node", "direction", "unit"};
      int f = 0;
      while (f < 4 && kFields[f] != field) ++f;
      if (eq == std::string_view::npos || f == 4) {
        Fail(number, 0,
             fmt::format("{}: '{}' must be name=…, node=…, direction=… or unit=…", key,
                         Shown(token)));
      }
      if (seen[f]) Fail(number, 0, fmt::format("{}: {} is given twice", key, field));
      seen[f] = true;
      const std::string_view raw = token.substr(eq + 1);
      const std::optional<std::string> text = PercentDecode(raw);
      if (!text) {
        Fail(number, 0,
             fmt::format("{}: {}='{}' has a '%' not followed by two hex digits", key, field,
                         Shown(raw)));
      }
      if (f == 0) ch.name = *text;
      if (f == 3) ch.unit = *text;
      if (f == 1 || f == 2) {
        const std::optional<int> id = ParseInt(*text);
        if (!id || (f == 2 && (*id < -6 || *id > 6))) {
          Fail(number, 0,
               fmt::format("{}: {} must be an integer{}; got '{}'", key, field,
                           f == 2 ? " in -6…6" : "", Shown(*text)));
        }
        (f == 1 ? ch.node : ch.direction) = *id;
      }
    }
    if (!seen[0] || ch.name.empty()) Fail(number, 0, fmt::format("{}: name=… is missing", key));
    return ch;
  }

  void Columns(int number, std::string_view line) {
    const std::vector<std::string_view> fields = Split(line, ',');
    if (Trim(fields[0]) != "f_hz") {
      Fail(number, 1,
           fmt::format("the first column must be 'f_hz'; got '{}'", Shown(Trim(fields[0]))));
    }
    if (fields.size() < 2) {
      Fail(number, 0, "the column header has no re(OUT/IN),im(OUT/IN) columns after f_hz");
    }
    const bool declared = declared_outputs_;
    // Without a comment header the names come from the columns, in order of appearance.
    for (size_t c = 1; c < fields.size(); ++c) {
      const int col = static_cast<int>(c) + 1;
      const std::string_view h = Trim(fields[c]);
      const auto split = SplitColumn(h);
      if (!split) {
        Fail(number, col,
             fmt::format("column header '{}' must be re(OUTPUT/INPUT) or im(OUTPUT/INPUT)",
                         Shown(h)));
      }
      const auto [part, inner] = *split;
      int i = -1, j = -1;
      if (declared) {
        const auto found = Matches(inner, outputs_, inputs_);
        if (found.empty()) {
          Fail(number, col,
               fmt::format("column header '{}' does not name an output and an input declared in "
                           "the comment header (outputs {}; inputs {})",
                           Shown(h), Shown(Names(outputs_)), Shown(Names(inputs_))));
        }
        if (found.size() > 1) {
          Fail(number, col,
               fmt::format("column header '{}' is ambiguous: the names contain '/'", Shown(h)));
        }
        std::tie(i, j) = found[0];
      } else {
        const size_t slash = inner.find('/');
        if (slash == std::string_view::npos ||
            inner.find('/', slash + 1) != std::string_view::npos) {
          Fail(number, col,
               fmt::format("column header '{}' must hold exactly one '/' between the output and "
                           "the input name (or declare the channels in a comment header)",
                           Shown(h)));
        }
        const std::string_view a = inner.substr(0, slash), b = inner.substr(slash + 1);
        if (a.empty() || b.empty()) {
          Fail(number, col, fmt::format("column header '{}' has an empty channel name", Shown(h)));
        }
        i = IndexOf(outputs_, a);
        if (i < 0) {
          outputs_.push_back({std::string(a), 0, 0, ""});
          i = static_cast<int>(outputs_.size()) - 1;
        }
        j = IndexOf(inputs_, b);
        if (j < 0) {
          inputs_.push_back({std::string(b), 0, 0, ""});
          j = static_cast<int>(inputs_.size()) - 1;
        }
      }
      columns_.push_back({part, i, j});
      headers_.emplace_back(h);
    }
    // Every (output, input) pair needs its re and its im exactly once.
    const size_t p = outputs_.size(), m = inputs_.size();
    std::vector<int> where(2 * p * m, 0);  // 1-based column, 0 = none
    for (size_t c = 0; c < columns_.size(); ++c) {
      const auto& [part, i, j] = columns_[c];
      int& w = where[2 * (static_cast<size_t>(i) + p * static_cast<size_t>(j)) +
                     static_cast<size_t>(part)];
      if (w != 0) {
        Fail(number, static_cast<int>(c) + 2,
             fmt::format("column '{}' repeats column {} ('{}')", Shown(headers_[c]), w,
                         Shown(headers_[static_cast<size_t>(w) - 2])));
      }
      w = static_cast<int>(c) + 2;
    }
    for (size_t j = 0; j < m; ++j) {
      for (size_t i = 0; i < p; ++i) {
        const int re = where[2 * (i + p * j)], im = where[2 * (i + p * j) + 1];
        const std::string pair = fmt::format("{}/{}", outputs_[i].name, inputs_[j].name);
        if (re != 0 && im == 0) {
          Fail(number, re, fmt::format("re({0}) has no matching im({0}) column", pair));
        }
        if (re == 0 && im != 0) {
          Fail(number, im, fmt::format("im({0}) has no matching re({0}) column", pair));
        }
        if (re == 0) {
          Fail(number, 0,
               fmt::format("there are no columns re({0}) and im({0}); the columns name outputs "
                           "({1}) and inputs ({2}), and a full {3}×{4} matrix needs re and im "
                           "of every pair",
                           pair, Names(outputs_), Names(inputs_), p, m));
        }
      }
    }
    p_ = p;
    m_ = m;
  }

  static std::string Names(const std::vector<ChannelInfo>& channels) {
    std::string s;
    for (const auto& c : channels) s += (s.empty() ? "" : ", ") + c.name;
    return s;
  }

  void Row(int number, std::string_view line) {
    const std::vector<std::string_view> fields = Split(line, ',');
    if (fields.size() != columns_.size() + 1) {
      Fail(number, 0,
           fmt::format("the row has {} fields; expected {} like the column header on line {}",
                       fields.size(), columns_.size() + 1, header_line_));
    }
    const size_t k = f_hz_.size();
    values_.resize(values_.size() + 2 * p_ * m_);
    for (size_t c = 0; c < fields.size(); ++c) {
      const std::string_view s = Trim(fields[c]);
      const std::string_view what = c == 0 ? std::string_view("f_hz") : headers_[c - 1];
      bool out_of_range = false;
      const std::optional<double> v = ParseNumber(s, &out_of_range);
      const int col = static_cast<int>(c) + 1;
      if (!v) {
        Fail(number, col,
             fmt::format("{} must be a number{}; got '{}'", what,
                         out_of_range ? " in the range of a double" : "", Shown(s)));
      }
      if (!std::isfinite(*v))
        Fail(number, col, fmt::format("{} must be finite; got '{}'", what, Shown(s)));
      if (c == 0) {
        if (*v < 0.0) Fail(number, col, fmt::format("f_hz must be >= 0; got {}", s));
        if (k > 0 && !(*v > f_hz_.back())) {
          Fail(
              number, col,
              fmt::format("f_hz must be strictly increasing; {} follows {:.17g}", s, f_hz_.back()));
        }
        f_hz_.push_back(*v);
      } else {
        const auto& [part, i, j] = columns_[c - 1];
        values_[2 * (k * p_ * m_ + static_cast<size_t>(i) + p_ * static_cast<size_t>(j)) +
                static_cast<size_t>(part)] = *v;
      }
    }
  }

  FrfMatrix Build() {
    FrfMatrix out;
    out.outputs = outputs_;
    out.inputs = inputs_;
    out.function = function_;
    std::vector<std::string> in_names, out_names;
    for (const auto& c : inputs_) in_names.push_back(c.name);
    for (const auto& c : outputs_) out_names.push_back(c.name);
    Eigen::VectorXd f(static_cast<Eigen::Index>(f_hz_.size()));
    for (size_t k = 0; k < f_hz_.size(); ++k) f[static_cast<Eigen::Index>(k)] = f_hz_[k];
    lti::FrequencyGrid grid;
    try {
      grid = lti::FrequencyGrid::FromHz(f);
    } catch (const std::invalid_argument& e) {
      // Only reachable if 2π f overflows; the rows were checked one by one above.
      Fail(header_line_, 1, e.what());
    }
    out.response =
        lti::FrequencyResponse(std::move(grid), static_cast<int>(p_), static_cast<int>(m_),
                               std::move(in_names), std::move(out_names));
    for (size_t k = 0; k < f_hz_.size(); ++k) {
      for (size_t j = 0; j < m_; ++j) {
        for (size_t i = 0; i < p_; ++i) {
          const size_t e = 2 * (k * p_ * m_ + i + p_ * j);
          out.response(static_cast<int>(k), static_cast<int>(i), static_cast<int>(j)) = {
              values_[e], values_[e + 1]};
        }
      }
    }
    return out;
  }

  struct Column {
    int part;  // 0 re, 1 im
    int i, j;  // output, input
  };

  const std::string& source_;
  std::vector<std::pair<int, std::string_view>> lines_;
  FunctionType function_ = FunctionType::kFrf;
  bool declared_outputs_ = false, declared_inputs_ = false;
  int last_channel_line_ = 0, header_line_ = 0;
  std::vector<ChannelInfo> outputs_, inputs_;
  std::vector<Column> columns_;
  std::vector<std::string> headers_;
  size_t p_ = 0, m_ = 0;
  std::vector<double> f_hz_;
  std::vector<double> values_;  // per frequency, p×m column-major, re and im interleaved
};

// Why `name` cannot be a column name, or "".
std::string BadName(const std::string& name) {
  if (name.empty()) return "is empty";
  if (IsBlank(name.front()) || IsBlank(name.back())) {
    return "starts or ends with a blank (space, tab, CR, VT or FF)";
  }
  for (const char ch : name) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == ',') return "contains ','";
    if (c < 0x20 || c == 0x7F) return "contains a control character";
  }
  return "";
}

std::string ChannelLine(const char* key, const ChannelInfo& c) {
  return fmt::format("# {}: name={} node={} direction={} unit={}\n", key, PercentEncode(c.name),
                     c.node, c.direction, PercentEncode(c.unit));
}

}  // namespace

std::string FormatFrfCsv(const FrfMatrix& m) {
  try {
    m.Validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("FormatFrfCsv(): {}", e.what()));
  }
  const auto& G = m.response;
  if (G.num_outputs() == 0 || G.num_inputs() == 0 || G.num_frequencies() == 0) {
    throw std::invalid_argument(
        fmt::format("FormatFrfCsv(): the matrix must have at least one output, input and "
                    "frequency; got {}×{}×{}.",
                    G.num_outputs(), G.num_inputs(), G.num_frequencies()));
  }
  for (const auto* side : {&m.outputs, &m.inputs}) {
    const char* what = side == &m.outputs ? "output" : "input";
    for (size_t c = 0; c < side->size(); ++c) {
      const std::string& name = (*side)[c].name;
      if (const std::string why = BadName(name); !why.empty()) {
        throw std::invalid_argument(
            fmt::format("FormatFrfCsv(): {} {} name '{}' {}; it cannot be a CSV column name.", what,
                        c + 1, name, why));
      }
      if (IndexOf(*side, name) != static_cast<int>(c)) {
        throw std::invalid_argument(fmt::format(
            "FormatFrfCsv(): {} {} repeats the name '{}'; the columns would be ambiguous.", what,
            c + 1, name));
      }
    }
  }
  for (const auto& o : m.outputs) {
    for (const auto& i : m.inputs) {
      if (Matches(o.name + "/" + i.name, m.outputs, m.inputs).size() != 1) {
        throw std::invalid_argument(fmt::format(
            "FormatFrfCsv(): the column re({}/{}) would be ambiguous: with '/' in the names it "
            "splits into more than one output and input.",
            o.name, i.name));
      }
    }
  }
  std::string text = fmt::format("{}\n# function: {}\n", kFrfCsvTag, ToString(m.function));
  for (const auto& c : m.outputs) text += ChannelLine("output", c);
  for (const auto& c : m.inputs) text += ChannelLine("input", c);
  text += "f_hz";
  for (const auto& o : m.outputs) {
    for (const auto& i : m.inputs) text += fmt::format(",re({0}/{1}),im({0}/{1})", o.name, i.name);
  }
  text += '\n';
  const Eigen::VectorXd hz = G.grid().hz();
  for (int k = 0; k < G.num_frequencies(); ++k) {
    fmt::format_to(std::back_inserter(text), "{:.17g}", hz(k));
    for (int i = 0; i < G.num_outputs(); ++i) {
      for (int j = 0; j < G.num_inputs(); ++j) {
        fmt::format_to(std::back_inserter(text), ",{:.17g},{:.17g}", G(k, i, j).real(),
                       G(k, i, j).imag());
      }
    }
    text += '\n';
  }
  return text;
}

FrfMatrix ParseFrfCsv(const std::string& text, const std::string& source) {
  return CsvParser(text, source).Parse();
}

FrfMatrix ReadFrfCsv(const std::string& path) {
  return ParseFrfCsv(ReadFile(path, kMaxFrfFileBytes), path);
}

void WriteFrfCsv(const FrfMatrix& m, const std::string& path) {
  WriteFileAtomically(path, FormatFrfCsv(m));
}

}  // namespace metabeam::io
