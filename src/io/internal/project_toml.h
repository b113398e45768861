#pragma once
// The TOML reading shared by the project file's parts: typed access to keys with messages
// that name the file, the line, the key, the value and what was expected, and the decimal
// conversion of file units to SI.

#include <fmt/format.h>
#include <toml++/toml.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "metabeam/beam/beam_spec.h"
#include "metabeam/io/project.h"

namespace metabeam::io::internal {

// File units of the beam model as decimal exponents of their SI unit.
inline constexpr int kMm = -3;   // mm → m
inline constexpr int kGpa = 9;   // GPa → Pa
inline constexpr int kNf = -9;   // nF → F
inline constexpr int kMohm = 6;  // MΩ → Ω
inline constexpr int kKohm = 3;  // kΩ → Ω

// Converts a value from file units by shifting the decimal exponent of its shortest decimal
// form, so that 0.2 mm becomes exactly the double nearest to 0.2e-3, as the literal in C++
// would; a multiplication by 1e-3 rounds twice and can miss it by one ulp.
inline double ScaleDecimal(double value, int exponent) {
  if (exponent == 0 || value == 0.0 || !std::isfinite(value)) return value;
  char buf[64];
  const auto written = std::to_chars(buf, buf + sizeof buf, value, std::chars_format::scientific);
  const std::string_view text(buf, static_cast<size_t>(written.ptr - buf));
  const size_t e = text.find('e');
  const std::string_view mantissa = text.substr(0, e);
  std::string_view exp_text = text.substr(e + 1);
  if (!exp_text.empty() && exp_text.front() == '+') exp_text.remove_prefix(1);
  int exp = 0;
  std::from_chars(exp_text.data(), exp_text.data() + exp_text.size(), exp);
  const std::string shifted = fmt::format("{}e{}", mantissa, exp + exponent);
  double result = 0.0;
  const auto parsed = std::from_chars(shifted.data(), shifted.data() + shifted.size(), result);
  if (parsed.ec != std::errc()) return value * std::pow(10.0, exponent);
  return result;
}

class TomlReader {
 public:
  explicit TomlReader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(const toml::node* node, const std::string& what) const {
    if (node && node->source().begin.line > 0) {
      throw std::invalid_argument(
          fmt::format("{}:{}: {}", source_, node->source().begin.line, what));
    }
    throw std::invalid_argument(fmt::format("{}: {}", source_, what));
  }

  void CheckKeys(const toml::table& table, const std::string& prefix,
                 const std::set<std::string>& known) const {
    for (const auto& [key, node] : table) {
      if (!known.count(std::string(key.str()))) {
        std::string list;
        for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
        Fail(&node,
             fmt::format("unknown key '{}{}' (expected one of: {}).", prefix, key.str(), list));
      }
    }
  }

  // The table `name` (a full key such as "patch.ceramic") inside `parent`, checked against its
  // known keys; nullptr if absent.
  const toml::table* Table(const toml::table& parent, const std::string& name,
                           const std::set<std::string>& known) const {
    const std::string_view key = std::string_view(name).substr(name.rfind('.') + 1);
    const toml::node* node = parent.get(key);
    if (!node) return nullptr;
    const toml::table* table = node->as_table();
    if (!table) Fail(node, fmt::format("{} must be a table; got {}.", name, Describe(*node)));
    CheckKeys(*table, name + ".", known);
    return table;
  }

  double Number(const toml::node& node, const std::string& key) const {
    if (auto v = node.value<double>(); v && (node.is_floating_point() || node.is_integer())) {
      if (!std::isfinite(*v)) Fail(&node, fmt::format("{} must be finite; got {}.", key, *v));
      return *v;
    }
    Fail(&node, fmt::format("{} must be a number; got {}.", key, Describe(node)));
  }

  // table.key in file units, converted to SI by the decimal `exponent`, into `out` if present.
  void Read(const toml::table* table, const std::string& prefix, const char* key, double& out,
            int exponent = 0) const {
    if (!table) return;
    if (const toml::node* n = table->get(key)) out = Quantity(*n, prefix + key, exponent);
  }

  double Quantity(const toml::node& node, const std::string& key, int exponent) const {
    const double value = Number(node, key);
    const double si = ScaleDecimal(value, exponent);
    if (!std::isfinite(si)) Fail(&node, fmt::format("{} is out of range; got {}.", key, value));
    // A subnormal value has lost its precision, and its reciprocal overflows.
    if (si != 0.0 && std::abs(si) < std::numeric_limits<double>::min()) {
      Fail(&node, fmt::format("{} is too small to compute with (below {:g} in SI units); got {}.",
                              key, std::numeric_limits<double>::min(), value));
    }
    return si;
  }

  int64_t Integer(const toml::node& node, const std::string& key, int64_t lo, int64_t hi) const {
    if (!node.is_integer())
      Fail(&node, fmt::format("{} must be an integer; got {}.", key, Describe(node)));
    const int64_t v = node.value<int64_t>().value();
    if (v < lo || v > hi)
      Fail(&node, fmt::format("{} must be an integer in [{}, {}]; got {}.", key, lo, hi, v));
    return v;
  }

  // One of `choices` (quoted in the message), as an index into them.
  size_t Choice(const toml::node& node, const std::string& key,
                const std::vector<std::string>& choices) const {
    if (node.is_string()) {
      const std::string v = node.value<std::string>().value();
      for (size_t i = 0; i < choices.size(); ++i) {
        if (v == choices[i]) return i;
      }
    }
    std::string list;
    for (size_t i = 0; i < choices.size(); ++i) {
      list += fmt::format("{}\"{}\"", i == 0 ? "" : (i + 1 == choices.size() ? " or " : ", "),
                          choices[i]);
    }
    Fail(&node, fmt::format("{} must be {}; got {}.", key, list, Describe(node)));
  }

  bool Bool(const toml::node& node, const std::string& key) const {
    if (!node.is_boolean())
      Fail(&node, fmt::format("{} must be true or false; got {}.", key, Describe(node)));
    return node.value<bool>().value();
  }

  void Positive(const toml::node& node, const std::string& key, double value) const {
    if (!(value > 0.0)) Fail(&node, fmt::format("{} must be > 0; got {}.", key, value));
  }

  // A non-empty array of numbers, or one number as a list of one when `scalar_ok`.
  std::vector<double> NumberList(const toml::node& node, const std::string& key,
                                 bool scalar_ok = false) const {
    if (scalar_ok && (node.is_floating_point() || node.is_integer())) return {Number(node, key)};
    const toml::array* arr = node.as_array();
    if (!arr || arr->empty()) {
      Fail(&node, fmt::format("{} must be a non-empty array of numbers; got {}.", key,
                              arr ? std::string("an empty array") : TypeOf(node)));
    }
    std::vector<double> values;
    for (size_t k = 0; k < arr->size(); ++k)
      values.push_back(Number(*arr->get(k), fmt::format("{}[{}]", key, k)));
    return values;
  }

  std::pair<double, double> Range(const toml::node& node, const std::string& key) const {
    const toml::array* arr = node.as_array();
    if (!arr || arr->size() != 2) {
      Fail(&node,
           fmt::format("{} must be an array of two numbers [lo, hi]; got {}.", key, TypeOf(node)));
    }
    const double lo = Number(*arr->get(0), key + "[0]"), hi = Number(*arr->get(1), key + "[1]");
    if (!(lo > 0.0 && hi > lo)) {
      Fail(&node, fmt::format("{} must satisfy 0 < lo < hi; got [{}, {}].", key, lo, hi));
    }
    return {lo, hi};
  }

  // A scalar as TOML spells it (strings in quotes, floats with a decimal point), or the type of
  // an array or table, for "got …" in messages.
  static std::string Describe(const toml::node& node) {
    if (node.is_string()) return fmt::format("\"{}\"", node.value<std::string>().value());
    if (node.is_integer()) return fmt::format("{}", node.value<int64_t>().value());
    if (node.is_boolean()) return node.value<bool>().value() ? "true" : "false";
    if (node.is_floating_point()) {
      std::string text = fmt::format("{}", node.value<double>().value());
      if (text.find_first_of(".eni") == std::string::npos) text += ".0";
      return text;
    }
    return TypeOf(node);
  }

  static std::string TypeOf(const toml::node& node) {
    std::ostringstream ss;
    ss << node.type();
    return ss.str();
  }

 private:
  std::string source_;
};

// The face names of the project file.

// The beam model of a project with a [beam] table, before `modes.frequency_of_interest_hz` is
// known and before validation (project_beam.cc). `centers_derived` tells whether the cell
// centres were computed from count, pitch and first centre rather than listed.
beam::BeamSpec ReadBeamSpec(const TomlReader& read, const toml::table& root, bool& centers_derived);

// The node a SpecError about `field` is reported at (project_beam.cc).
const toml::node* NodeFor(const toml::table& root, const std::string& field, bool centers_derived);

// [digital], [excitation] and [estimation]: the sampled-data experiment (project_experiment.cc).
void ReadExperiment(const TomlReader& read, const toml::table& root, Project& project);

}  // namespace metabeam::io::internal
