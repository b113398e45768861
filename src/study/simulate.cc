#include "metabeam/study/simulate.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "metabeam/control/resonant_bank.h"

namespace metabeam::study {

using nlohmann::json;

void SimulateOptions::Validate() const {
  if (duration_s && (!(*duration_s > 0.0) || !std::isfinite(*duration_s))) {
    throw std::invalid_argument(
        fmt::format("SimulateOptions: duration_s must be > 0 s; got {}.", *duration_s));
  }
  if (amplitude_v && (!(*amplitude_v > 0.0) || !std::isfinite(*amplitude_v))) {
    throw std::invalid_argument(
        fmt::format("SimulateOptions: amplitude_v must be > 0; got {}.", *amplitude_v));
  }
}

SimulationSetup PrepareSimulation(const io::Project& given, const SimulateOptions& options) {
  options.Validate();
  io::Project project = ExperimentProject(given);
  sysid::ExperimentSpec spec = project.experiment;
  if (options.duration_s) spec.excitation.duration_s = *options.duration_s;
  if (options.kind) spec.excitation.kind = *options.kind;
  if (options.input) spec.excitation = spec.excitation.AtInput(*options.input);
  if (options.amplitude_v) spec.excitation.amplitude_v = *options.amplitude_v;
  spec.record_commands = options.record_commands;
  spec.Validate();
  if (project.measured_plant && project.measured_plant->model == "none") {
    throw std::invalid_argument(fmt::format(
        "{}: the sampled-data experiment needs a state-space model, and a measured plant with "
        "plant.model = \"none\" has none; set plant.model = \"fit\" to simulate a fitted model.",
        io::KeyPlace(project, "plant.model")));
  }
  ProjectPlant loaded = LoadProjectPlant(project);
  control::ControllerBank bank = MakeProjectBank(project, loaded.plant);
  if (spec.excitation_cell >= loaded.plant.num_cells()) {
    throw std::invalid_argument(fmt::format("{}: excitation.cell must be a cell in 1…{}; got {}.",
                                            project.path, loaded.plant.num_cells(),
                                            spec.excitation_cell + 1));
  }
  return {std::move(project), std::move(spec), std::move(loaded), std::move(bank)};
}

sysid::ExperimentResult RunSimulation(const SimulationSetup& setup) {
  return sysid::RunExperiment(setup.loaded.plant.model(), setup.bank, setup.spec);
}

QuantizationSummary SummarizeQuantization(const sysid::ExperimentResult& r) {
  QuantizationSummary s;
  for (const auto& q : r.quantization) {
    s.max_coefficient_error = std::max(s.max_coefficient_error, q.max_coefficient_error);
    s.max_pole_displacement = std::max(s.max_pole_displacement, q.pole_displacement);
  }
  return s;
}

namespace {

// The estimate against the predictions, per cell: f, then x_k/x_e as re/im and coherence.
std::string ExperimentCsv(const sysid::ExperimentResult& r, bool predicted) {
  const int n = static_cast<int>(r.estimated.cols());
  std::string out = "f_hz";
  for (int k = 0; k < n; ++k) {
    if (predicted) {
      out +=
          fmt::format(",digital_re_{0},digital_im_{0},continuous_re_{0},continuous_im_{0}", k + 1);
    } else {
      out += fmt::format(",re_{0},im_{0},coherence_{0}", k + 1);
    }
  }
  out += "\n";
  for (Eigen::Index f = 0; f < r.f_hz.size(); ++f) {
    out += fmt::format("{:.17g}", r.f_hz(f));
    for (int k = 0; k < n; ++k) {
      if (predicted) {
        out += fmt::format(",{:.17g},{:.17g},{:.17g},{:.17g}", r.digital(f, k).real(),
                           r.digital(f, k).imag(), r.continuous(f, k).real(),
                           r.continuous(f, k).imag());
      } else {
        out += fmt::format(",{:.17g},{:.17g},{:.17g}", r.estimated(f, k).real(),
                           r.estimated(f, k).imag(), r.coherence(f, k));
      }
    }
    out += "\n";
  }
  return out;
}

}  // namespace

std::string EstimatedCsv(const sysid::ExperimentResult& r) { return ExperimentCsv(r, false); }
std::string PredictedCsv(const sysid::ExperimentResult& r) { return ExperimentCsv(r, true); }

std::string TipCsv(const sysid::ExperimentResult& r) {
  if (!r.tip) throw std::invalid_argument("TipCsv(): the experiment did not excite the base.");
  const sysid::TipResult& t = *r.tip;
  std::string out =
      "f_hz,re,im,coherence,digital_re,digital_im,continuous_re,continuous_im,open_re,open_im\n";
  for (Eigen::Index f = 0; f < r.f_hz.size(); ++f) {
    out += fmt::format(
        "{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},"
        "{:.17g}\n",
        r.f_hz(f), t.estimated(f).real(), t.estimated(f).imag(), t.coherence(f),
        t.digital(f).real(), t.digital(f).imag(), t.continuous(f).real(), t.continuous(f).imag(),
        t.open_loop(f).real(), t.open_loop(f).imag());
  }
  return out;
}

std::string TimeSeriesCsv(const digital::SimulationRecord& rec, bool base) {
  const int n = static_cast<int>(rec.sensors.size());
  std::string out = base ? "t_s,a_base_ms2" : "t_s,d_v";
  for (int i = 0; i < n; ++i) out += fmt::format(",y{}_v", i + 1);
  for (int i = 0; i < static_cast<int>(rec.commands.size()); ++i)
    out += fmt::format(",u{}_v", i + 1);
  out += "\n";
  for (size_t k = 0; k < rec.injected.size(); ++k) {
    out += fmt::format("{:.8g},{:.10g}", static_cast<double>(k) / rec.fs_hz, rec.injected[k]);
    for (int i = 0; i < n; ++i) out += fmt::format(",{:.10g}", rec.sensors[i][k]);
    for (const auto& c : rec.commands) out += fmt::format(",{:.10g}", c[k]);
    out += "\n";
  }
  return out;
}

json ExperimentJson(const sysid::ExperimentResult& r, const sysid::ExperimentSpec& spec) {
  json j;
  j["rms_db_error"] = r.end_to_end.rms_db_error;
  j["max_db_error"] = r.end_to_end.max_db_error;
  j["coherence_threshold"] = spec.coherence_threshold;
  j["coherent_fraction"] = r.end_to_end.coherent_fraction();
  j["coherent_bins"] = r.end_to_end.coherent_bins;
  j["band_bins"] = r.end_to_end.band_bins;
  j["digital_vs_continuous_db"] = r.cost.digital_vs_continuous_db;
  j["plant_sampling_db"] = r.cost.plant_sampling_db;
  j["delay_effect_db"] = r.cost.delay_effect_db;
  j["digital_vs_delayed_db"] = r.cost.digital_vs_delayed_db;
  j["rms_db_error_against_continuous"] = r.against_continuous.rms_db_error;
  const auto& s = r.record.saturation;
  j["saturation_count"] = s.total();
  j["saturation"] = {{"adc", s.adc},
                     {"controller", s.controller},
                     {"dac", s.dac},
                     {"amplifier", s.amplifier},
                     {"accelerometer", s.accelerometer}};
  j["real_time_factor"] = r.record.real_time_factor;
  j["samples"] = r.record.injected.size();
  j["fs_hz"] = spec.digital.fs_hz;
  j["delay_samples"] = spec.digital.delay_samples;
  j["stable"] = r.stable();
  j["spectral_radius"] = r.stability.spectral_radius;
  const bool base = spec.excitation.input == digital::ExcitationInput::kBase;
  j["excitation"] = {
      {"kind", digital::KindName(spec.excitation.kind, spec.excitation.input)},
      {"input", base ? "base" : "actuator"},
      {"cell", spec.excitation_cell + 1},
      {base ? "amplitude_ms2" : "amplitude_v", spec.excitation.amplitude_v},
      {"f_lo_hz", spec.excitation.f_lo_hz},
      {"f_hi_hz", spec.excitation.f_hi_hz},
      {"duration_s", static_cast<double>(r.record.injected.size()) / spec.digital.fs_hz}};
  j["digital_depth_db"] = r.cost.digital_bandgap.depth_db;
  j["continuous_depth_db"] = r.cost.continuous_bandgap.depth_db;
  // An unbounded limit has no value (null): the loop was stable at every scale tried.
  const auto limit = [](double value, control::GainLimitStatus status) {
    return status == control::GainLimitStatus::kUnbounded ? json(nullptr) : json(value);
  };
  j["digital_gain_scale_limit"] =
      limit(r.cost.digital_gain_scale_limit, r.cost.digital_limit_status);
  j["continuous_gain_scale_limit"] =
      limit(r.cost.continuous_gain_scale_limit, r.cost.continuous_limit_status);
  j["digital_limit_status"] = control::ToString(r.cost.digital_limit_status);
  j["continuous_limit_status"] = control::ToString(r.cost.continuous_limit_status);
  json q = json::array();
  for (const digital::QuantizationReport& x : r.quantization) {
    q.push_back(
        {{"max_coefficient_error", x.max_coefficient_error},
         {"pole_displacement", x.pole_displacement},
         {"stable", x.stable},
         {"output_error_bound",
          std::isfinite(x.output_error_bound) ? json(x.output_error_bound) : json(nullptr)}});
  }
  j["quantization"] = q;
  if (r.tip) {
    // The tip/base transmissibility from the accelerometers.
    const sysid::TipResult& t = *r.tip;
    j["tip"] = {
        {"rms_db_error", t.end_to_end.rms_db_error},
        {"max_db_error", t.end_to_end.max_db_error},
        {"coherent_fraction", t.end_to_end.coherent_fraction()},
        {"coherent_bins", t.end_to_end.coherent_bins},
        {"band_bins", t.end_to_end.band_bins},
        {"rms_db_error_against_continuous", t.against_continuous.rms_db_error},
        {"digital_vs_continuous_db", t.digital_vs_continuous_db},
        {"digital_depth_db", t.digital_bandgap.depth_db},
        {"continuous_depth_db", t.continuous_bandgap.depth_db},
        {"accelerometer_fs_hz", t.readings.fs_hz},
        {"accelerometer_samples", t.readings.tip.size()},
    };
  }
  return j;
}

digital::ControllerExport ExportProjectBank(const io::Project& project,
                                            const ProjectPlant& loaded) {
  return ExportBank(project, MakeProjectBank(project, loaded.plant));
}

digital::ControllerExport ExportBank(const io::Project& project,
                                     const control::ControllerBank& bank) {
  const digital::DigitalSpec& d = project.experiment.digital;
  return digital::MakeControllerExport(bank.laws(), d.fs_hz, d.method, d.delay_samples, d.fixed,
                                       project.path);
}

}  // namespace metabeam::study
