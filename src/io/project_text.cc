#include "metabeam/io/project_text.h"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <string_view>

#include "io/internal/project_toml.h"
#include "metabeam/digital/biquad.h"
#include "metabeam/digital/excitation.h"
#include "metabeam/sysid/welch.h"

namespace metabeam::io {
namespace {

using internal::kGpa;
using internal::kKohm;
using internal::kMm;
using internal::kMohm;
using internal::kNf;

// A TOML basic string: quotes, backslashes and control characters escaped.
std::string Quoted(const std::string& text) {
  std::string out = "\"";
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20 || c == 0x7f) {
      out += fmt::format("\\u{:04X}", c);
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

// Writes tables of `key = value  # comment` lines.
class Writer {
 public:
  explicit Writer(const ProjectTextOptions& options) : options_(options) {}

  void Table(const std::string& name) {
    if (!out_.str().empty()) out_ << '\n';
    out_ << '[' << name << "]\n";
    table_ = name;
  }
  void Raw(const std::string& key, const std::string& value) {
    const std::string full = table_ + "." + key;
    std::string line = fmt::format("{} = {}", key, value);
    if (const auto it = options_.comments.find(full); it != options_.comments.end()) {
      if (line.size() < 34) line.resize(34, ' ');
      line += "  # " + it->second;
    }
    out_ << line << '\n';
  }
  void Number(const std::string& key, double si, int exponent = 0) {
    Raw(key, FileNumber(si, exponent));
  }
  void Integer(const std::string& key, long long value) { Raw(key, fmt::format("{}", value)); }
  void Bool(const std::string& key, bool value) { Raw(key, value ? "true" : "false"); }
  void String(const std::string& key, const std::string& value) { Raw(key, Quoted(value)); }
  void Numbers(const std::string& key, const std::vector<double>& si, int exponent = 0) {
    std::string list = "[";
    for (size_t i = 0; i < si.size(); ++i) list += (i ? ", " : "") + FileNumber(si[i], exponent);
    Raw(key, list + "]");
  }
  void Strings(const std::string& key, const std::vector<std::string>& values) {
    std::string list = "[";
    for (size_t i = 0; i < values.size(); ++i) list += (i ? ", " : "") + Quoted(values[i]);
    Raw(key, list + "]");
  }
  void Header(const std::vector<std::string>& lines) {
    for (const std::string& line : lines) out_ << (line.empty() ? "#" : "# " + line) << '\n';
    if (!lines.empty()) out_ << '\n';
  }
  std::string Text() const { return out_.str(); }

 private:
  const ProjectTextOptions& options_;
  std::ostringstream out_;
  std::string table_;
};

std::string RelativePath(const std::string& path, const std::string& base_dir) {
  namespace fs = std::filesystem;
  const fs::path base = base_dir.empty() ? fs::path(".") : fs::path(base_dir);
  std::error_code ec;
  const fs::path rel = fs::proximate(fs::path(path), base, ec);
  return (ec ? fs::path(path) : rel).generic_string();
}

void WriteBeam(Writer& w, const beam::BeamSpec& spec, const ProjectTextOptions& options) {
  w.Table("beam");
  w.Number("length_mm", spec.beam.length, kMm);
  w.Number("width_mm", spec.beam.width, kMm);
  w.Number("thickness_mm", spec.beam.thickness, kMm);
  w.Number("youngs_modulus_gpa", spec.beam.youngs_modulus, kGpa);
  w.Number("density_kg_m3", spec.beam.density);

  w.Table("cells");
  if (options.uniform_cells) {
    w.Integer("count", spec.num_cells());
    w.Number("first_center_mm", options.uniform_cells->first, kMm);
    w.Number("pitch_mm", options.uniform_cells->second, kMm);
  } else {
    w.Numbers("centers_mm", spec.cell_centers, kMm);
  }
  std::vector<double> coupling(spec.num_cells());
  for (int i = 0; i < spec.num_cells(); ++i) coupling[i] = spec.coupling(i);
  w.Numbers("coupling", coupling);

  const beam::PatchSpec& p = spec.patch;
  w.Table("patch");
  w.String("actuator_face", beam::ToString(p.actuator_face));
  w.String("sensor_face", beam::ToString(p.sensor_face));
  w.Table("patch.laminate");
  w.Number("length_mm", p.laminate.length, kMm);
  w.Number("width_mm", p.laminate.width, kMm);
  w.Number("thickness_mm", p.laminate.thickness, kMm);
  w.Number("youngs_modulus_gpa", p.laminate.youngs_modulus, kGpa);
  w.Number("density_kg_m3", p.laminate.density);
  w.Table("patch.ceramic");
  w.Number("length_mm", p.ceramic.length, kMm);
  w.Number("width_mm", p.ceramic.width, kMm);
  w.Number("thickness_mm", p.ceramic.thickness, kMm);
  w.Number("offset_mm", p.ceramic.offset, kMm);
  w.Number("d31_c_per_n", p.ceramic.d31);
  w.Number("s11e_m2_per_n", p.ceramic.s11e);
  w.Number("relative_permittivity", p.ceramic.relative_permittivity);
  w.Number("density_kg_m3", p.ceramic.density);
  w.Table("patch.bond");
  w.Number("thickness_mm", p.bond.thickness, kMm);
  w.Number("youngs_modulus_gpa", p.bond.youngs_modulus, kGpa);
  w.Number("density_kg_m3", p.bond.density);

  w.Table("damping");
  w.Number("zeta", spec.damping.zeta);
  std::string modes = "[";
  for (size_t k = 0; k < spec.damping.per_mode.size(); ++k) {
    const auto& [mode, zeta] = spec.damping.per_mode[k];
    modes += fmt::format("{}{{ mode = {}, zeta = {} }}", k ? ", " : "", mode, FileNumber(zeta));
  }
  w.Raw("modes", modes + "]");

  const beam::ElectricalSpec& e = spec.electrical;
  w.Table("electrical");
  w.String("sensing", beam::ToString(e.sensing));
  if (e.patch_capacitance) w.Number("patch_capacitance_nf", *e.patch_capacitance, kNf);
  w.Table("electrical.charge_amplifier");
  w.Number("feedback_capacitance_nf", e.charge_amplifier.feedback_capacitance, kNf);
  w.Number("feedback_resistance_mohm", e.charge_amplifier.feedback_resistance, kMohm);
  w.Number("input_resistance_kohm", e.charge_amplifier.input_resistance, kKohm);
  w.Number("cable_capacitance_nf", e.charge_amplifier.cable_capacitance, kNf);
  w.Table("electrical.voltage_mode");
  w.Number("input_resistance_mohm", e.voltage_mode.input_resistance, kMohm);
  w.Table("electrical.actuator_amplifier");
  w.Number("gain", e.actuator_amplifier.gain);
  w.Number("output_min_v", e.actuator_amplifier.output_min);
  w.Number("output_max_v", e.actuator_amplifier.output_max);
  w.Number("patch_min_v", e.actuator_amplifier.patch_min);
  w.Number("patch_max_v", e.actuator_amplifier.patch_max);

  w.Table("mesh");
  w.Number("max_element_mm", spec.mesh.max_element_length, kMm);

  w.Table("modes");
  if (spec.modes.count)
    w.Integer("count", *spec.modes.count);
  else
    w.String("count", "auto");
  w.Number("cutoff_factor", spec.modes.cutoff_factor);
  w.Integer("min_per_cell", spec.modes.min_per_cell);
}

void WriteController(Writer& w, const control::ResonantBankSpec& c) {
  w.Table("controller");
  w.String("law", "resonant_low_pass");
  if (!c.fcs_hz.empty())
    w.Numbers("fc_hz", c.fcs_hz);
  else
    w.Number("fc_hz", c.fc_hz);
  if (!c.zetas.empty())
    w.Numbers("zeta", c.zetas);
  else
    w.Number("zeta", c.zeta);
  if (!c.gains.empty())
    w.Numbers("gains", c.gains);
  else if (c.gain)
    w.Number("gain", *c.gain);
  else
    w.Number("gain_fraction", c.gain_fraction);
  if (!c.signs.empty())
    w.Numbers("sign", c.signs);
  else if (c.sign)
    w.Number("sign", *c.sign);
  else
    w.String("sign", "auto");
}

void WriteAnalysis(Writer& w, const AnalysisConfig& a) {
  w.Table("analysis");
  w.Number("f_start_hz", a.f_start_hz);
  w.Number("f_stop_hz", a.f_stop_hz);
  w.Integer("points", a.points);
  w.String("spacing", a.log_spacing ? "log" : "linear");
  w.Integer("excitation", a.excitation);
  w.Numbers("window", {a.window_lo, a.window_hi});
  w.Numbers("band", {a.band_lo, a.band_hi});
  w.Numbers("targets_hz", a.targets_hz);
  w.Numbers("thresholds_db", a.thresholds_db);
  w.Number("light_damping", a.light_damping);
}

void WriteExperiment(Writer& w, const sysid::ExperimentSpec& x) {
  const digital::DigitalSpec& d = x.digital;
  w.Table("digital");
  w.Number("fs_hz", d.fs_hz);
  w.Integer("delay_samples", d.delay_samples);
  w.String("discretization", digital::ToString(d.method));
  w.Bool("fixed_point", d.fixed_point);
  w.String("rounding", digital::ToString(d.fixed.rounding));
  w.Integer("coefficient_bits", d.fixed.coefficients.word);
  w.Integer("coefficient_fraction", d.fixed.coefficients.fraction);
  w.Integer("signal_bits", d.fixed.signals.word);
  w.Integer("signal_fraction", d.fixed.signals.fraction);
  w.Bool("quantize_converters", d.quantize);
  for (const auto& [name, conv] : {std::pair{"adc", &d.adc}, std::pair{"dac", &d.dac}}) {
    w.Table(std::string("digital.") + name);
    w.Number("min_v", conv->min_v);
    w.Number("max_v", conv->max_v);
    w.Integer("bits", conv->bits);
  }
  w.Table("digital.amplifier");
  w.Bool("enabled", d.amplifier.has_value());
  if (d.amplifier) {
    w.Number("gain", d.amplifier->gain);
    w.Number("bias_v", d.amplifier->bias_v);
    w.Number("min_v", d.amplifier->min_v);
    w.Number("max_v", d.amplifier->max_v);
  }

  const digital::ExcitationSpec& e = x.excitation;
  w.Table("excitation");
  const bool base = e.input == digital::ExcitationInput::kBase;
  w.String("kind", digital::KindName(e.kind, e.input));
  w.Integer("cell", x.excitation_cell + 1);
  w.Number(base ? "amplitude_ms2" : "amplitude_v", e.amplitude_v);
  w.Number("f_lo_hz", e.f_lo_hz);
  w.Number("f_hi_hz", e.f_hi_hz);
  w.Number("duration_s", e.duration_s);
  w.Number("fade_s", e.fade_s);
  w.Integer("period_samples", e.multisine_period);
  w.Integer("seed", static_cast<long long>(e.seed));
  w.Number("sensor_noise_rms_v", e.sensor_noise_rms_v);

  // The accelerometers only matter to a base excitation; other files leave them out unless set.
  const digital::AccelerometerSpec& a = x.accelerometers;
  if (base || !(a == digital::AccelerometerSpec{})) {
    w.Table("accelerometers");
    w.Integer("rate_multiple", a.rate_multiple);
    w.Integer("oversample", a.oversample);
    w.Number("sensitivity_v_per_ms2", a.sensitivity_v_per_ms2);
    w.Number("min_v", a.adc.min_v);
    w.Number("max_v", a.adc.max_v);
    w.Integer("bits", a.adc.bits);
    w.Number("noise_rms_v", a.noise_rms_v);
  }

  w.Table("estimation");
  w.Integer("segment_length", x.welch.segment_length);
  w.Number("overlap", x.welch.overlap);
  w.String("window", sysid::ToString(x.welch.window));
  w.Number("coherence_threshold", x.coherence_threshold);
}

}  // namespace

std::string FileNumber(double si, int exponent) {
  const double value = internal::ScaleDecimal(si, -exponent);
  char buf[64];
  const auto written = std::to_chars(buf, buf + sizeof buf, value);
  std::string text(buf, static_cast<size_t>(written.ptr - buf));
  // A TOML float needs a fraction or an exponent; "400" would be an integer (also accepted,
  // but the file reads better with the float spelled as one).
  if (text.find_first_of(".e") == std::string::npos) text += ".0";
  // to_chars writes "1e-10"; TOML accepts that spelling.
  return text;
}

std::string ProjectText(const Project& project, const ProjectTextOptions& options) {
  Writer w(options);
  w.Header(options.header);
  if (project.beam) {
    WriteBeam(w, *project.beam, options);
    if (project.calibration) {
      const CalibrationSource& c = *project.calibration;
      w.Table("calibration");
      w.String("measured", RelativePath(c.measured, options.base_dir));
      if (!c.date.empty()) w.String("date", c.date);
      w.Strings("free", c.free);
      if (c.sigma > 0.0) w.Number("sigma", c.sigma);
    }
  } else if (project.measured_plant) {
    const MeasuredPlantConfig& m = *project.measured_plant;
    w.Table("plant");
    w.String("frf", RelativePath(m.frf, options.base_dir));
    if (!m.sensors.empty()) w.Strings("sensors", m.sensors);
    if (!m.actuators.empty()) w.Strings("actuators", m.actuators);
    w.String("model", m.model);
    w.Integer("unstable_poles", m.unstable_poles);
  } else {
    w.Table("plant");
    w.String("file", RelativePath(project.plant_file, options.base_dir));
  }
  WriteController(w, project.controller.bank);
  WriteAnalysis(w, project.analysis);
  if (!project.measured.closed_loop.empty()) {
    w.Table("measured");
    w.String("closed_loop", RelativePath(project.measured.closed_loop, options.base_dir));
  }
  WriteExperiment(w, project.experiment);
  return w.Text();
}

}  // namespace metabeam::io
