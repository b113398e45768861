// The sampled-data experiment's tables of a project file: [digital], [excitation],
// [accelerometers] and [estimation] (docs/project-file.md).

#include <fmt/format.h>
#include <toml++/toml.h>

#include <string>
#include <tuple>
#include <vector>

#include "io/internal/project_toml.h"
#include "metabeam/digital/biquad.h"

namespace metabeam::io::internal {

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
                     {"kind", "cell", "amplitude_v", "amplitude_ms2", "f_lo_hz", "f_hi_hz",
                      "duration_s", "fade_s", "period_samples", "seed", "sensor_noise_rms_v"})) {
    digital::ExcitationSpec& e = x.excitation;
    if (const toml::node* n = t->get("kind")) {
      const std::vector<std::string> names = {
          "log_chirp",      "linear_chirp",      "multisine",      "noise",      "chirp",
          "base_log_chirp", "base_linear_chirp", "base_multisine", "base_noise", "base_chirp"};
      digital::ExcitationInput input = e.input;
      std::tie(e.kind, input) =
          digital::ParseKindName(names[read.Choice(*n, "excitation.kind", names)]);
      e = e.AtInput(input);
    }
    // The amplitude's key carries its unit: volts at an actuator, m/s² at the base.
    const bool base = e.input == digital::ExcitationInput::kBase;
    const char* wrong = base ? "amplitude_v" : "amplitude_ms2";
    if (const toml::node* n = t->get(wrong)) {
      read.Fail(n, base ? "excitation.amplitude_v is an actuator's amplitude in V; a base "
                          "excitation takes excitation.amplitude_ms2 (m/s²)."
                        : "excitation.amplitude_ms2 is the base's amplitude in m/s²; an actuator "
                          "excitation takes excitation.amplitude_v (V).");
    }
    if (const toml::node* n = t->get("cell"))
      x.excitation_cell = static_cast<int>(read.Integer(*n, "excitation.cell", 1, 100000)) - 1;
    auto positive = [&](const char* key, double& out) {
      if (const toml::node* n = t->get(key)) {
        const std::string k = std::string("excitation.") + key;
        read.Positive(*n, k, out = read.Number(*n, k));
      }
    };
    positive(base ? "amplitude_ms2" : "amplitude_v", e.amplitude_v);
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
  if (const toml::table* t = read.Table(root, "accelerometers",
                                        {"rate_multiple", "oversample", "sensitivity_v_per_ms2",
                                         "min_v", "max_v", "bits", "noise_rms_v"})) {
    digital::AccelerometerSpec& a = x.accelerometers;
    if (const toml::node* n = t->get("rate_multiple"))
      a.rate_multiple = static_cast<int>(read.Integer(
          *n, "accelerometers.rate_multiple", 1, digital::AccelerometerSpec::kMaxRateMultiple));
    if (const toml::node* n = t->get("oversample"))
      a.oversample = static_cast<int>(read.Integer(*n, "accelerometers.oversample", 1,
                                                   digital::AccelerometerSpec::kMaxOversample));
    if (const toml::node* n = t->get("sensitivity_v_per_ms2"))
      read.Positive(
          *n, "accelerometers.sensitivity_v_per_ms2",
          a.sensitivity_v_per_ms2 = read.Number(*n, "accelerometers.sensitivity_v_per_ms2"));
    read.Read(t, "accelerometers.", "min_v", a.adc.min_v);
    read.Read(t, "accelerometers.", "max_v", a.adc.max_v);
    if (const toml::node* n = t->get("bits"))
      a.adc.bits = static_cast<int>(read.Integer(*n, "accelerometers.bits", 1, 32));
    if (!(a.adc.min_v < a.adc.max_v)) {
      read.Fail(t->get("max_v") ? t->get("max_v") : t->get("min_v"),
                fmt::format("accelerometers.max_v must be > accelerometers.min_v ({}); got {}.",
                            a.adc.min_v, a.adc.max_v));
    }
    if (const toml::node* n = t->get("noise_rms_v")) {
      a.noise_rms_v = read.Number(*n, "accelerometers.noise_rms_v");
      if (!(a.noise_rms_v >= 0.0)) {
        read.Fail(n,
                  fmt::format("accelerometers.noise_rms_v must be >= 0; got {}.", a.noise_rms_v));
      }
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
  x.fc_hz = project.controller.bank.ReferenceFcHz();
  try {
    x.Validate();
  } catch (const std::invalid_argument& e) {
    read.Fail(root.get("excitation") ? root.get("excitation") : root.get("digital"), e.what());
  }
}

}  // namespace metabeam::io::internal
