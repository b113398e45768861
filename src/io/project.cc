#include "metabeam/io/project.h"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <tuple>
#include <vector>

#include "metabeam/digital/biquad.h"
#include "metabeam/io/atomic_file.h"

namespace metabeam::io {
namespace {

// File units of the beam model as decimal exponents of their SI unit.
constexpr int kMm = -3;   // mm → m
constexpr int kGpa = 9;   // GPa → Pa
constexpr int kNf = -9;   // nF → F
constexpr int kMohm = 6;  // MΩ → Ω
constexpr int kKohm = 3;  // kΩ → Ω

// The beam model's tables other than [beam]; they are allowed only with [beam].
const std::vector<std::string> kBeamTables = {"cells",      "patch", "damping",
                                              "electrical", "mesh",  "modes"};

// Converts a value from file units by shifting the decimal exponent of its shortest decimal
// form, so that 0.2 mm becomes exactly the double nearest to 0.2e-3, as the literal in C++
// would; a multiplication by 1e-3 rounds twice and can miss it by one ulp.
double ScaleDecimal(double value, int exponent) {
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
beam::Face ReadFace(const TomlReader& read, const toml::node& node, const std::string& key) {
  return read.Choice(node, key, {"top", "bottom"}) == 0 ? beam::Face::kTop : beam::Face::kBottom;
}

// The beam model of a project with a [beam] table, before `modes.frequency_of_interest_hz` is
// known and before validation. `centers_derived` tells whether the cell centres were computed
// from count, pitch and first centre rather than listed.
beam::BeamSpec ReadBeamSpec(const TomlReader& read, const toml::table& root,
                            bool& centers_derived) {
  beam::BeamSpec spec = beam::BeamSpec::Seed();

  const toml::table* b =
      read.Table(root, "beam",
                 {"length_mm", "width_mm", "thickness_mm", "youngs_modulus_gpa", "density_kg_m3"});
  read.Read(b, "beam.", "length_mm", spec.beam.length, kMm);
  read.Read(b, "beam.", "width_mm", spec.beam.width, kMm);
  read.Read(b, "beam.", "thickness_mm", spec.beam.thickness, kMm);
  read.Read(b, "beam.", "youngs_modulus_gpa", spec.beam.youngs_modulus, kGpa);
  read.Read(b, "beam.", "density_kg_m3", spec.beam.density);

  // Seed defaults for the uniform layout: 7 cells at 30 + 50 (i − 1) mm.
  centers_derived = true;
  if (const toml::table* c =
          read.Table(root, "cells", {"count", "pitch_mm", "first_center_mm", "centers_mm"})) {
    if (const toml::node* list = c->get("centers_mm")) {
      for (const char* other : {"count", "pitch_mm", "first_center_mm"}) {
        if (c->get(other)) {
          read.Fail(list, fmt::format("cells.centers_mm cannot be given with cells.{}: give "
                                      "either centers_mm or count, pitch_mm and first_center_mm.",
                                      other));
        }
      }
      const toml::array* arr = list->as_array();
      if (!arr || arr->empty()) {
        read.Fail(list,
                  fmt::format("cells.centers_mm must be a non-empty array of numbers; got {}.",
                              arr ? "[]" : TomlReader::Describe(*list)));
      }
      spec.cell_centers.clear();
      for (size_t i = 0; i < arr->size(); ++i) {
        spec.cell_centers.push_back(
            read.Quantity(*arr->get(i), fmt::format("cells.centers_mm[{}]", i), kMm));
      }
      centers_derived = false;
    } else {
      int count = 7;
      double pitch = 0.050, first = 0.030;
      if (const toml::node* n = c->get("count"))
        count = static_cast<int>(read.Integer(*n, "cells.count", 1, 10000));
      if (const toml::node* n = c->get("pitch_mm")) {
        read.Positive(*n, "cells.pitch_mm", read.Number(*n, "cells.pitch_mm"));
        pitch = read.Quantity(*n, "cells.pitch_mm", kMm);
      }
      read.Read(c, "cells.", "first_center_mm", first, kMm);
      spec.cell_centers = beam::BeamSpec::UniformCenters(count, first, pitch);
    }
  }

  beam::PatchSpec& patch = spec.patch;
  if (const toml::table* p = read.Table(
          root, "patch", {"actuator_face", "sensor_face", "laminate", "ceramic", "bond"})) {
    if (const toml::node* n = p->get("actuator_face"))
      patch.actuator_face = ReadFace(read, *n, "patch.actuator_face");
    if (const toml::node* n = p->get("sensor_face"))
      patch.sensor_face = ReadFace(read, *n, "patch.sensor_face");

    const toml::table* lam = read.Table(
        *p, "patch.laminate",
        {"length_mm", "width_mm", "thickness_mm", "youngs_modulus_gpa", "density_kg_m3"});
    read.Read(lam, "patch.laminate.", "length_mm", patch.laminate.length, kMm);
    read.Read(lam, "patch.laminate.", "width_mm", patch.laminate.width, kMm);
    read.Read(lam, "patch.laminate.", "thickness_mm", patch.laminate.thickness, kMm);
    read.Read(lam, "patch.laminate.", "youngs_modulus_gpa", patch.laminate.youngs_modulus, kGpa);
    read.Read(lam, "patch.laminate.", "density_kg_m3", patch.laminate.density);

    const toml::table* cer =
        read.Table(*p, "patch.ceramic",
                   {"length_mm", "width_mm", "thickness_mm", "offset_mm", "d31_c_per_n",
                    "s11e_m2_per_n", "relative_permittivity", "density_kg_m3"});
    read.Read(cer, "patch.ceramic.", "length_mm", patch.ceramic.length, kMm);
    read.Read(cer, "patch.ceramic.", "width_mm", patch.ceramic.width, kMm);
    read.Read(cer, "patch.ceramic.", "thickness_mm", patch.ceramic.thickness, kMm);
    read.Read(cer, "patch.ceramic.", "offset_mm", patch.ceramic.offset, kMm);
    read.Read(cer, "patch.ceramic.", "d31_c_per_n", patch.ceramic.d31);
    read.Read(cer, "patch.ceramic.", "s11e_m2_per_n", patch.ceramic.s11e);
    read.Read(cer, "patch.ceramic.", "relative_permittivity", patch.ceramic.relative_permittivity);
    read.Read(cer, "patch.ceramic.", "density_kg_m3", patch.ceramic.density);

    const toml::table* bond =
        read.Table(*p, "patch.bond", {"thickness_mm", "youngs_modulus_gpa", "density_kg_m3"});
    read.Read(bond, "patch.bond.", "thickness_mm", patch.bond.thickness, kMm);
    read.Read(bond, "patch.bond.", "youngs_modulus_gpa", patch.bond.youngs_modulus, kGpa);
    read.Read(bond, "patch.bond.", "density_kg_m3", patch.bond.density);
  }

  if (const toml::table* d = read.Table(root, "damping", {"zeta", "modes"})) {
    read.Read(d, "damping.", "zeta", spec.damping.zeta);
    if (const toml::node* list = d->get("modes")) {
      const toml::array* arr = list->as_array();
      if (!arr) {
        read.Fail(list, fmt::format("damping.modes must be an array of {{ mode = N, zeta = Z }} "
                                    "tables; got {}.",
                                    TomlReader::Describe(*list)));
      }
      std::map<int64_t, const toml::node*> seen;
      for (size_t k = 0; k < arr->size(); ++k) {
        const std::string name = fmt::format("damping.modes[{}]", k);
        const toml::node& item = *arr->get(k);
        const toml::table* t = item.as_table();
        if (!t) {
          read.Fail(&item, fmt::format("{} must be a table {{ mode = N, zeta = Z }}; got {}.", name,
                                       TomlReader::Describe(item)));
        }
        read.CheckKeys(*t, name + ".", {"mode", "zeta"});
        const toml::node* mode = t->get("mode");
        const toml::node* zeta = t->get("zeta");
        if (!mode || !zeta) read.Fail(&item, fmt::format("{} must give both mode and zeta.", name));
        const int64_t m = read.Integer(*mode, name + ".mode", 1, 100000);
        if (const auto [it, fresh] = seen.emplace(m, mode); !fresh) {
          read.Fail(mode, fmt::format("{}.mode repeats mode {}, already given at line {}.", name, m,
                                      it->second->source().begin.line));
        }
        spec.damping.per_mode.emplace_back(static_cast<int>(m), read.Number(*zeta, name + ".zeta"));
      }
    }
  }

  beam::ElectricalSpec& el = spec.electrical;
  if (const toml::table* e = read.Table(root, "electrical",
                                        {"sensing", "patch_capacitance_nf", "charge_amplifier",
                                         "voltage_mode", "actuator_amplifier"})) {
    if (const toml::node* n = e->get("sensing")) {
      el.sensing = read.Choice(*n, "electrical.sensing", {"charge_amplifier", "voltage"}) == 0
                       ? beam::Sensing::kChargeAmplifier
                       : beam::Sensing::kVoltage;
    }
    if (const toml::node* n = e->get("patch_capacitance_nf"))
      el.patch_capacitance = read.Quantity(*n, "electrical.patch_capacitance_nf", kNf);

    const std::string ca_name = "electrical.charge_amplifier.";
    const toml::table* ca = read.Table(*e, "electrical.charge_amplifier",
                                       {"feedback_capacitance_nf", "feedback_resistance_mohm",
                                        "input_resistance_kohm", "cable_capacitance_nf"});
    read.Read(ca, ca_name, "feedback_capacitance_nf", el.charge_amplifier.feedback_capacitance,
              kNf);
    read.Read(ca, ca_name, "feedback_resistance_mohm", el.charge_amplifier.feedback_resistance,
              kMohm);
    read.Read(ca, ca_name, "input_resistance_kohm", el.charge_amplifier.input_resistance, kKohm);
    read.Read(ca, ca_name, "cable_capacitance_nf", el.charge_amplifier.cable_capacitance, kNf);

    const toml::table* vm = read.Table(*e, "electrical.voltage_mode", {"input_resistance_mohm"});
    read.Read(vm, "electrical.voltage_mode.", "input_resistance_mohm",
              el.voltage_mode.input_resistance, kMohm);

    const std::string amp_name = "electrical.actuator_amplifier.";
    const toml::table* amp =
        read.Table(*e, "electrical.actuator_amplifier",
                   {"gain", "output_min_v", "output_max_v", "patch_min_v", "patch_max_v"});
    read.Read(amp, amp_name, "gain", el.actuator_amplifier.gain);
    read.Read(amp, amp_name, "output_min_v", el.actuator_amplifier.output_min);
    read.Read(amp, amp_name, "output_max_v", el.actuator_amplifier.output_max);
    read.Read(amp, amp_name, "patch_min_v", el.actuator_amplifier.patch_min);
    read.Read(amp, amp_name, "patch_max_v", el.actuator_amplifier.patch_max);
  }

  const toml::table* mesh = read.Table(root, "mesh", {"max_element_mm"});
  read.Read(mesh, "mesh.", "max_element_mm", spec.mesh.max_element_length, kMm);

  if (const toml::table* m =
          read.Table(root, "modes", {"count", "cutoff_factor", "min_per_cell"})) {
    if (const toml::node* n = m->get("count")) {
      if (n->is_string()) {
        read.Choice(*n, "modes.count", {"auto"});
      } else if (n->is_integer()) {
        spec.modes.count = static_cast<int>(read.Integer(*n, "modes.count", 1, 100000));
      } else {
        read.Fail(n, fmt::format("modes.count must be \"auto\" or an integer; got {}.",
                                 TomlReader::Describe(*n)));
      }
    }
    read.Read(m, "modes.", "cutoff_factor", spec.modes.cutoff_factor);
    if (const toml::node* n = m->get("min_per_cell"))
      spec.modes.min_per_cell = static_cast<int>(read.Integer(*n, "modes.min_per_cell", 0, 1000));
  }
  return spec;
}

// The keys that, when `field` itself is not in the file, most likely set the value a
// SpecError is about, best first; the field's parent tables follow them.
std::vector<std::string> RelatedKeys(const std::string& field, bool centers_derived) {
  static const std::map<std::string, std::vector<std::string>> kRelated = {
      {"patch.laminate.width_mm", {"beam.width_mm"}},
      {"patch.ceramic.length_mm", {"patch.laminate.length_mm"}},
      {"patch.ceramic.width_mm", {"patch.laminate.width_mm"}},
      {"patch.ceramic.offset_mm", {"patch.ceramic.thickness_mm", "patch.laminate.thickness_mm"}},
      {"patch.sensor_face", {"patch.actuator_face"}},
      {"electrical.actuator_amplifier.output_max_v",
       {"electrical.actuator_amplifier.output_min_v"}},
      {"electrical.actuator_amplifier.patch_max_v", {"electrical.actuator_amplifier.patch_min_v"}},
      {"mesh.max_element_mm", {"beam.length_mm"}},
  };
  std::vector<std::string> keys;
  if (const auto it = kRelated.find(field); it != kRelated.end()) keys = it->second;
  if (field.rfind("cells.centers_mm[", 0) == 0) {
    // A uniform layout: the first centre comes from first_center_mm, the others from the pitch.
    if (centers_derived) {
      keys.push_back(field == "cells.centers_mm[0]" ? "cells.first_center_mm" : "cells.pitch_mm");
      keys.insert(keys.end(), {"cells.count", "cells.first_center_mm"});
    }
    keys.insert(keys.end(), {"patch.laminate.length_mm", "beam.length_mm"});
  }
  return keys;
}

// The node a SpecError about `field` is reported at: the key itself, a related key, the nearest
// enclosing table, or else the [beam] table. Nodes without a source line are skipped.
const toml::node* NodeFor(const toml::table& root, const std::string& field, bool centers_derived) {
  std::vector<std::string> candidates = {field};
  for (const std::string& key : RelatedKeys(field, centers_derived)) candidates.push_back(key);
  for (std::string path = field;;) {
    const size_t cut = path.find_last_of(".[");
    if (cut == std::string::npos || cut == 0) break;
    path.resize(cut);
    candidates.push_back(path);
  }
  candidates.push_back("beam");
  for (const std::string& path : candidates) {
    const toml::node* node = root.at_path(path).node();
    if (node && node->source().begin.line > 0) return node;
  }
  return nullptr;
}

}  // namespace

namespace {

// [digital], [excitation] and [estimation]: the sampled-data experiment (docs/project-file.md).
void ReadExperiment(const TomlReader& read, const toml::table& root, Project& project) {
  sysid::ExperimentSpec& x = project.experiment;
  digital::DigitalSpec& d = x.digital;
  // The amplifier's limits default to the beam model's (BD300 output within the patch's
  // limits, biased at the middle of that range); a plant file has none unless given.
  if (project.beam) {
    const beam::ActuatorAmplifierSpec& a = project.beam->electrical.actuator_amplifier;
    digital::AmplifierLimits lim;
    lim.gain = a.gain;
    lim.min_v = std::max(a.output_min, a.patch_min);
    lim.max_v = std::min(a.output_max, a.patch_max);
    lim.bias_v = 0.5 * (lim.min_v + lim.max_v);
    d.amplifier = lim;
  }
  if (const toml::table* t =
          read.Table(root, "digital",
                     {"fs_hz", "delay_samples", "discretization", "fixed_point", "rounding",
                      "coefficient_bits", "coefficient_fraction", "signal_bits", "signal_fraction",
                      "quantize_converters", "adc", "dac", "amplifier"})) {
    if (const toml::node* n = t->get("fs_hz"))
      read.Positive(*n, "digital.fs_hz", d.fs_hz = read.Number(*n, "digital.fs_hz"));
    if (const toml::node* n = t->get("delay_samples"))
      d.delay_samples = static_cast<int>(
          read.Integer(*n, "digital.delay_samples", 0, digital::DigitalSpec::kMaxDelaySamples));
    if (const toml::node* n = t->get("discretization")) {
      const std::vector<std::string> names = {"tustin_prewarp", "tustin", "zoh", "matched"};
      d.method = digital::DiscretizationFromString(
          names[read.Choice(*n, "digital.discretization", names)]);
    }
    if (const toml::node* n = t->get("fixed_point"))
      d.fixed_point = read.Bool(*n, "digital.fixed_point");
    if (const toml::node* n = t->get("rounding")) {
      const std::vector<std::string> names = {"nearest", "truncate"};
      d.fixed.rounding =
          digital::RoundingFromString(names[read.Choice(*n, "digital.rounding", names)]);
    }
    auto bits = [&](const char* key, int& out, int lo, int hi) {
      if (const toml::node* n = t->get(key))
        out = static_cast<int>(read.Integer(*n, std::string("digital.") + key, lo, hi));
    };
    bits("coefficient_bits", d.fixed.coefficients.word, 2, 64);
    bits("coefficient_fraction", d.fixed.coefficients.fraction, 0, 63);
    bits("signal_bits", d.fixed.signals.word, 2, digital::DigitalSpec::kMaxSignalWord);
    bits("signal_fraction", d.fixed.signals.fraction, 0, 63);
    for (const auto& [key, fmt_] :
         {std::pair{"coefficient", &d.fixed.coefficients}, std::pair{"signal", &d.fixed.signals}}) {
      if (fmt_->fraction >= fmt_->word) {
        const std::string k = std::string(key) + "_fraction";
        read.Fail(t->get(k) ? t->get(k) : t->get(std::string(key) + "_bits"),
                  fmt::format("digital.{}_fraction must be < digital.{}_bits ({}); got {}.", key,
                              key, fmt_->word, fmt_->fraction));
      }
    }
    if (const toml::node* n = t->get("quantize_converters"))
      d.quantize = read.Bool(*n, "digital.quantize_converters");
    for (const auto& [name, conv] : {std::pair{"adc", &d.adc}, std::pair{"dac", &d.dac}}) {
      const std::string full = std::string("digital.") + name;
      if (const toml::table* c = read.Table(*t, full, {"min_v", "max_v", "bits"})) {
        read.Read(c, full + ".", "min_v", conv->min_v);
        read.Read(c, full + ".", "max_v", conv->max_v);
        if (const toml::node* n = c->get("bits"))
          conv->bits = static_cast<int>(read.Integer(*n, full + ".bits", 1, 32));
        if (!(conv->min_v < conv->max_v)) {
          read.Fail(c->get("max_v") ? c->get("max_v") : t->get(name),
                    fmt::format("{}.max_v must be > {}.min_v ({}); got {}.", full, full,
                                conv->min_v, conv->max_v));
        }
      }
    }
    if (const toml::table* a =
            read.Table(*t, "digital.amplifier", {"enabled", "gain", "bias_v", "min_v", "max_v"})) {
      digital::AmplifierLimits lim = d.amplifier.value_or(digital::AmplifierLimits{});
      bool enabled = true;
      if (const toml::node* n = a->get("enabled"))
        enabled = read.Bool(*n, "digital.amplifier.enabled");
      if (const toml::node* n = a->get("gain"))
        read.Positive(*n, "digital.amplifier.gain",
                      lim.gain = read.Number(*n, "digital.amplifier.gain"));
      read.Read(a, "digital.amplifier.", "min_v", lim.min_v);
      read.Read(a, "digital.amplifier.", "max_v", lim.max_v);
      if (!a->get("bias_v") && (a->get("min_v") || a->get("max_v")))
        lim.bias_v = 0.5 * (lim.min_v + lim.max_v);
      read.Read(a, "digital.amplifier.", "bias_v", lim.bias_v);
      if (!(lim.min_v < lim.bias_v && lim.bias_v < lim.max_v)) {
        read.Fail(t->get("amplifier"),
                  fmt::format("digital.amplifier needs min_v < bias_v < max_v; got min_v {}, "
                              "bias_v {}, max_v {}.",
                              lim.min_v, lim.bias_v, lim.max_v));
      }
      if (enabled)
        d.amplifier = lim;
      else
        d.amplifier.reset();
    }
  }
  if (const toml::table* t =
          read.Table(root, "excitation",
                     {"kind", "cell", "amplitude_v", "f_lo_hz", "f_hi_hz", "duration_s", "fade_s",
                      "period_samples", "seed", "sensor_noise_rms_v"})) {
    digital::ExcitationSpec& e = x.excitation;
    if (const toml::node* n = t->get("kind")) {
      const std::vector<std::string> names = {"log_chirp", "linear_chirp", "multisine", "noise",
                                              "chirp"};
      e.kind = digital::ExcitationKindFromString(names[read.Choice(*n, "excitation.kind", names)]);
    }
    if (const toml::node* n = t->get("cell"))
      x.excitation_cell = static_cast<int>(read.Integer(*n, "excitation.cell", 1, 100000)) - 1;
    auto positive = [&](const char* key, double& out) {
      if (const toml::node* n = t->get(key)) {
        const std::string k = std::string("excitation.") + key;
        read.Positive(*n, k, out = read.Number(*n, k));
      }
    };
    positive("amplitude_v", e.amplitude_v);
    positive("f_lo_hz", e.f_lo_hz);
    positive("f_hi_hz", e.f_hi_hz);
    positive("duration_s", e.duration_s);
    if (!(e.f_hi_hz > e.f_lo_hz)) {
      read.Fail(t->get("f_hi_hz") ? t->get("f_hi_hz") : t->get("f_lo_hz"),
                fmt::format("excitation.f_hi_hz must be > excitation.f_lo_hz ({}); got {}.",
                            e.f_lo_hz, e.f_hi_hz));
    }
    if (!(e.f_hi_hz < d.fs_hz / 2)) {
      read.Fail(t->get("f_hi_hz") ? t->get("f_hi_hz") : nullptr,
                fmt::format("excitation.f_hi_hz must be below the Nyquist frequency {} Hz; got {}.",
                            d.fs_hz / 2, e.f_hi_hz));
    }
    if (const toml::node* n = t->get("fade_s")) {
      e.fade_s = read.Number(*n, "excitation.fade_s");
      if (!(e.fade_s >= 0.0 && 2 * e.fade_s < e.duration_s)) {
        read.Fail(n,
                  fmt::format("excitation.fade_s must be in [0, duration_s/2); got {}.", e.fade_s));
      }
    }
    if (const toml::node* n = t->get("period_samples"))
      e.multisine_period =
          static_cast<int>(read.Integer(*n, "excitation.period_samples", 16, 1 << 24));
    if (const toml::node* n = t->get("seed"))
      e.seed = static_cast<uint64_t>(read.Integer(*n, "excitation.seed", 0, INT64_MAX));
    if (const toml::node* n = t->get("sensor_noise_rms_v")) {
      e.sensor_noise_rms_v = read.Number(*n, "excitation.sensor_noise_rms_v");
      if (!(e.sensor_noise_rms_v >= 0.0)) {
        read.Fail(n, fmt::format("excitation.sensor_noise_rms_v must be >= 0; got {}.",
                                 e.sensor_noise_rms_v));
      }
    }
    if (project.beam && x.excitation_cell >= project.beam->num_cells()) {
      read.Fail(t->get("cell"), fmt::format("excitation.cell must be a cell in 1…{}; got {}.",
                                            project.beam->num_cells(), x.excitation_cell + 1));
    }
  }
  if (const toml::table* t = read.Table(
          root, "estimation", {"segment_length", "overlap", "window", "coherence_threshold"})) {
    if (const toml::node* n = t->get("segment_length"))
      x.welch.segment_length =
          static_cast<int>(read.Integer(*n, "estimation.segment_length", 8, 1 << 24));
    if (const toml::node* n = t->get("overlap")) {
      x.welch.overlap = read.Number(*n, "estimation.overlap");
      if (!(x.welch.overlap >= 0.0 && x.welch.overlap < 1.0))
        read.Fail(n, fmt::format("estimation.overlap must be in [0, 1); got {}.", x.welch.overlap));
    }
    if (const toml::node* n = t->get("window")) {
      x.welch.window = read.Choice(*n, "estimation.window", {"hann", "rectangular"}) == 0
                           ? sysid::Window::kHann
                           : sysid::Window::kRectangular;
    }
    if (const toml::node* n = t->get("coherence_threshold")) {
      x.coherence_threshold = read.Number(*n, "estimation.coherence_threshold");
      if (!(x.coherence_threshold >= 0.0 && x.coherence_threshold < 1.0)) {
        read.Fail(n, fmt::format("estimation.coherence_threshold must be in [0, 1); got {}.",
                                 x.coherence_threshold));
      }
    }
  }
  x.fc_hz = project.controller.bank.fc_hz;
  try {
    x.Validate();
  } catch (const std::invalid_argument& e) {
    read.Fail(root.get("excitation") ? root.get("excitation") : root.get("digital"), e.what());
  }
}

}  // namespace

Project ParseProject(const std::string& text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw std::invalid_argument(
        fmt::format("{}:{}: not valid TOML: {}", source, e.source().begin.line, e.description()));
  }
  TomlReader read(source);
  read.CheckKeys(root, "",
                 {"plant", "beam", "cells", "patch", "damping", "electrical", "mesh", "modes",
                  "controller", "analysis", "digital", "excitation", "estimation"});
  Project project;
  project.path = source;

  // Exactly one of the two ways to give the plant.
  const toml::node* plant_node = root.get("plant");
  const toml::node* beam_node = root.get("beam");
  if (plant_node && beam_node) {
    read.Fail(beam_node,
              fmt::format("[plant] (line {}) and [beam] are both given: a project takes either "
                          "[plant] file = \"...\" (a plant file) or a [beam] table (a beam "
                          "model), not both.",
                          plant_node->source().begin.line));
  }
  if (!plant_node && !beam_node) {
    read.Fail(nullptr,
              "a project needs either [plant] file = \"...\" (a plant file) or a [beam] table (a "
              "beam model); found neither.");
  }

  bool centers_derived = true;
  if (plant_node) {
    for (const std::string& name : kBeamTables) {
      if (const toml::node* node = root.get(name)) {
        read.Fail(node, fmt::format("[{}] is allowed only with a [beam] table (a beam model); "
                                    "this project names a plant file in [plant].",
                                    name));
      }
    }
    const toml::table* plant = plant_node->as_table();
    if (!plant) read.Fail(plant_node, "the table [plant] with key 'file' is required.");
    read.CheckKeys(*plant, "plant.", {"file"});
    const toml::node* file = plant->get("file");
    if (!file || !file->is_string()) {
      read.Fail(file ? file : plant_node, "plant.file must be a string naming a plant JSON file.");
    }
    std::filesystem::path plant_path(file->value<std::string>().value());
    if (plant_path.is_relative())
      plant_path = std::filesystem::path(source).parent_path() / plant_path;
    project.plant_file = plant_path.lexically_normal().string();
  } else {
    project.beam = ReadBeamSpec(read, root, centers_derived);
  }

  if (const toml::node* node = root.get("controller")) {
    const toml::table* t = node->as_table();
    if (!t) read.Fail(node, "controller must be a table.");
    read.CheckKeys(*t, "controller.",
                   {"law", "fc_hz", "zeta", "gain", "gain_fraction", "gains", "sign"});
    auto& c = project.controller.bank;
    if (const toml::node* n = t->get("law")) {
      if (!n->is_string() || n->value<std::string>().value() != "resonant_low_pass") {
        read.Fail(n,
                  fmt::format(
                      "controller.law must be \"resonant_low_pass\" (the only law so far); got {}.",
                      TomlReader::Describe(*n)));
      }
    }
    if (const toml::node* n = t->get("fc_hz"))
      read.Positive(*n, "controller.fc_hz", c.fc_hz = read.Number(*n, "controller.fc_hz"));
    if (const toml::node* n = t->get("zeta"))
      read.Positive(*n, "controller.zeta", c.zeta = read.Number(*n, "controller.zeta"));
    if (const toml::node* n = t->get("gain_fraction")) {
      read.Positive(*n, "controller.gain_fraction",
                    c.gain_fraction = read.Number(*n, "controller.gain_fraction"));
    }
    if (const toml::node* n = t->get("gain")) {
      c.gain = read.Number(*n, "controller.gain");
      if (*c.gain < 0.0)
        read.Fail(n, fmt::format("controller.gain must be >= 0; got {}.", *c.gain));
      if (t->get("gain_fraction"))
        read.Fail(n, "give controller.gain or controller.gain_fraction, not both.");
    }
    if (const toml::node* n = t->get("gains")) {
      c.gains = read.NumberList(*n, "controller.gains");
      for (size_t k = 0; k < c.gains.size(); ++k) {
        if (c.gains[k] < 0.0) {
          read.Fail(n, fmt::format("controller.gains[{}] must be >= 0; got {}.", k, c.gains[k]));
        }
      }
      if (t->get("gain") || t->get("gain_fraction")) {
        read.Fail(n, "give one of controller.gains, controller.gain and controller.gain_fraction.");
      }
    }
    if (const toml::node* n = t->get("sign"); n && n->is_array()) {
      c.signs = read.NumberList(*n, "controller.sign");
      for (size_t k = 0; k < c.signs.size(); ++k) {
        if (c.signs[k] != 1.0 && c.signs[k] != -1.0) {
          read.Fail(n, fmt::format("controller.sign[{}] must be 1 or -1; got {}.", k, c.signs[k]));
        }
      }
    } else if (n) {
      if (n->is_string()) {
        if (n->value<std::string>().value() != "auto") {
          read.Fail(n, fmt::format("controller.sign must be \"auto\", 1 or -1; got \"{}\".",
                                   n->value<std::string>().value()));
        }
      } else {
        const double s = read.Number(*n, "controller.sign");
        if (s != 1.0 && s != -1.0)
          read.Fail(n, fmt::format("controller.sign must be \"auto\", 1 or -1; got {}.", s));
        c.sign = s;
      }
    }
  }

  if (const toml::node* node = root.get("analysis")) {
    const toml::table* t = node->as_table();
    if (!t) read.Fail(node, "analysis must be a table.");
    read.CheckKeys(*t, "analysis.",
                   {"f_start_hz", "f_stop_hz", "points", "spacing", "excitation", "window", "band",
                    "targets_hz", "thresholds_db", "light_damping"});
    auto& a = project.analysis;
    if (const toml::node* n = t->get("f_start_hz"))
      read.Positive(*n, "analysis.f_start_hz",
                    a.f_start_hz = read.Number(*n, "analysis.f_start_hz"));
    if (const toml::node* n = t->get("f_stop_hz"))
      a.f_stop_hz = read.Number(*n, "analysis.f_stop_hz");
    if (!(a.f_stop_hz > a.f_start_hz)) {
      read.Fail(t->get("f_stop_hz") ? t->get("f_stop_hz") : node,
                fmt::format("analysis.f_stop_hz must be > analysis.f_start_hz ({}); got {}.",
                            a.f_start_hz, a.f_stop_hz));
    }
    if (const toml::node* n = t->get("points")) {
      if (!n->is_integer()) {
        read.Fail(
            n, fmt::format("analysis.points must be an integer; got {}.", TomlReader::TypeOf(*n)));
      }
      const int64_t points = n->value<int64_t>().value();
      if (points < 2 || points > 10'000'000) {
        read.Fail(n, fmt::format("analysis.points must be in [2, 10000000]; got {}.", points));
      }
      a.points = static_cast<int>(n->value<int64_t>().value());
    }
    if (const toml::node* n = t->get("spacing")) {
      const auto v = n->value<std::string>();
      if (!v || (*v != "log" && *v != "linear")) {
        read.Fail(n, fmt::format("analysis.spacing must be \"log\" or \"linear\"; got {}.",
                                 TomlReader::Describe(*n)));
      }
      a.log_spacing = *v == "log";
    }
    if (const toml::node* n = t->get("excitation")) {
      if (!n->is_integer()) {
        read.Fail(n, fmt::format("analysis.excitation must be an integer cell number >= 1; got {}.",
                                 TomlReader::TypeOf(*n)));
      }
      const int64_t cell = n->value<int64_t>().value();
      if (cell < 1 || cell > 100000) {
        read.Fail(n, fmt::format("analysis.excitation must be a cell number >= 1; got {}.", cell));
      }
      a.excitation = static_cast<int>(cell);
    }
    if (const toml::node* n = t->get("window"))
      std::tie(a.window_lo, a.window_hi) = read.Range(*n, "analysis.window");
    if (const toml::node* n = t->get("band"))
      std::tie(a.band_lo, a.band_hi) = read.Range(*n, "analysis.band");
    if (const toml::node* n = t->get("targets_hz")) {
      a.targets_hz = read.NumberList(*n, "analysis.targets_hz", true);
      for (size_t k = 0; k < a.targets_hz.size(); ++k) {
        if (!(a.targets_hz[k] > 0.0)) {
          read.Fail(
              n, fmt::format("analysis.targets_hz[{}] must be > 0; got {}.", k, a.targets_hz[k]));
        }
      }
    }
    if (const toml::node* n = t->get("thresholds_db")) {
      a.thresholds_db = read.NumberList(*n, "analysis.thresholds_db", true);
      for (size_t k = 0; k < a.thresholds_db.size(); ++k) {
        if (!(a.thresholds_db[k] > 0.0)) {
          read.Fail(n, fmt::format("analysis.thresholds_db[{}] must be > 0 dB; got {}.", k,
                                   a.thresholds_db[k]));
        }
      }
    }
    if (const toml::node* n = t->get("light_damping")) {
      a.light_damping = read.Number(*n, "analysis.light_damping");
      if (!(a.light_damping >= 0.0 && a.light_damping < 1.0)) {
        read.Fail(
            n, fmt::format("analysis.light_damping must be in [0, 1); got {}.", a.light_damping));
      }
    }
  }

  ReadExperiment(read, root, project);

  if (project.beam) {
    beam::BeamSpec& spec = *project.beam;
    spec.modes.frequency_of_interest_hz = project.analysis.f_stop_hz;
    try {
      spec.Validate();
    } catch (const beam::SpecError& e) {
      std::string message = e.what();
      if (centers_derived && e.field().rfind("cells.centers_mm[", 0) == 0) {
        message +=
            " The centres are cells.first_center_mm + i × cells.pitch_mm, i = 0 … cells.count − 1.";
      }
      read.Fail(NodeFor(root, e.field(), centers_derived), message);
    }
    if (project.analysis.excitation > spec.num_cells()) {
      const toml::node* n = root.at_path("analysis.excitation").node();
      read.Fail(n, fmt::format("analysis.excitation must be a cell in 1…{}; got {}.",
                               spec.num_cells(), project.analysis.excitation));
    }
  }
  return project;
}

Project ReadProject(const std::string& path) { return ParseProject(ReadFile(path), path); }

lti::FrequencyGrid AnalysisGrid(const AnalysisConfig& a) {
  return a.log_spacing ? lti::FrequencyGrid::LogarithmicHz(a.f_start_hz, a.f_stop_hz, a.points)
                       : lti::FrequencyGrid::LinearHz(a.f_start_hz, a.f_stop_hz, a.points);
}

analysis::BandgapOptions BandgapOptionsFor(const AnalysisConfig& a, double fc_hz) {
  analysis::BandgapOptions b;
  b.fc_hz = fc_hz;
  b.window_lo = a.window_lo;
  b.window_hi = a.window_hi;
  b.thresholds_db = a.thresholds_db;
  b.light_damping = a.light_damping;
  return b;
}

}  // namespace metabeam::io
