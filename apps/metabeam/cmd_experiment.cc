// The sampled-data experiment on the twin (`simulate`) and the controller bank for firmware
// (`export`).

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "cli_options.h"
#include "cli_output.h"
#include "commands.h"
#include "metabeam/digital/export.h"
#include "metabeam/io/atomic_file.h"
#include "metabeam/io/project.h"
#include "metabeam/lti/frequency_grid.h"
#include "metabeam/study/budget.h"
#include "metabeam/study/project_plant.h"
#include "metabeam/study/simulate.h"

namespace metabeam::cli {
namespace {

struct SimulateCommand {
  std::string project_path, out_dir, json_path, excitation;
  // NaN: not given (the project's [excitation] value stands).
  double duration_s = std::numeric_limits<double>::quiet_NaN();
  double amplitude_v = std::numeric_limits<double>::quiet_NaN();
  bool time_series = false;

  void Add(CLI::App& app, Action& run) {
    CLI::App* cmd = app.add_subcommand(
        "simulate",
        "the experiment on the twin: the controllers at the sample rate, a signal at one "
        "actuator or a shaker at the base, the estimated transmissibility against the "
        "prediction");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    AddNumberOption(cmd, "--duration", duration_s, "record length, s (default: [excitation])");
    cmd->add_option("--excitation", excitation,
                    "log_chirp (chirp), linear_chirp, multisine or noise at an actuator; "
                    "base_log_chirp (base_chirp), base_linear_chirp, base_multisine or base_noise "
                    "at the base (default: [excitation])");
    AddNumberOption(cmd, "--amplitude", amplitude_v,
                    "excitation amplitude, V at an actuator, m/s² at the base (default: "
                    "[excitation])");
    cmd->add_option("--out", out_dir,
                    "folder for estimated.csv, predicted.csv, tip.csv (base excitation) and the "
                    "time series");
    cmd->add_flag("--time-series", time_series, "also write time_series.csv (needs --out)");
    cmd->add_option("--json", json_path, "also write the comparison as JSON");
    cmd->callback([this, &run] { run = [this] { return Run(); }; });
  }

  int Run() const {
    if (time_series && out_dir.empty())
      throw std::invalid_argument("--time-series needs --out DIR.");
    study::SimulateOptions options;
    if (!std::isnan(duration_s)) {
      if (!(duration_s > 0.0) || !std::isfinite(duration_s))
        throw std::invalid_argument(fmt::format("--duration must be > 0 s; got {}.", duration_s));
      options.duration_s = duration_s;
    }
    if (!std::isnan(amplitude_v)) {
      if (!(amplitude_v > 0.0) || !std::isfinite(amplitude_v))
        throw std::invalid_argument(fmt::format("--amplitude must be > 0; got {}.", amplitude_v));
      options.amplitude_v = amplitude_v;
    }
    if (!excitation.empty()) {
      try {
        std::tie(options.kind, options.input) = digital::ParseKindName(excitation);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(fmt::format("--excitation: {}", e.what()));
      }
    }
    options.record_commands = time_series;
    const io::Project read = io::ReadProject(project_path);
    // Before any work: every output, checked against every input.
    const std::vector<std::string> inputs = ProjectInputs(project_path, read);
    std::vector<std::string> files = {"estimated.csv", "predicted.csv", "tip.csv"};
    if (time_series) files.push_back("time_series.csv");
    CheckOutputs({json_path}, inputs, out_dir, files);
    {
      const double duration = options.duration_s.value_or(read.experiment.excitation.duration_s);
      io::Project experiment = study::ExperimentProject(read);
      if (options.input) experiment.experiment.excitation.input = *options.input;
      CheckResources(study::EstimateSimulation(
          experiment, ProjectSize(experiment), duration, time_series, time_series,
          options.duration_s ? fmt::format("--duration {:g}", duration)
                             : study::ProjectDriver(read, "excitation.duration_s",
                                                    fmt::format("{:g}", duration))));
    }
    const study::SimulationSetup setup = study::PrepareSimulation(read, options);
    const io::Project& project = setup.project;
    const sysid::ExperimentSpec& spec = setup.spec;
    const control::ControllerBank& bank = setup.bank;
    const auto& e = spec.excitation;
    if (setup.loaded.twin)
      for (const auto& note : setup.loaded.twin->notes) fmt::print(stderr, "note: {}\n", note);
    fmt::print("project     {}\nplant       {}\n", project_path, setup.loaded.description);
    if (project.beam && !project.beam->modes.count) {
      fmt::print(
          "modes       up to {:g} × f_s = {:.4g} kHz: under the hold, modes near and above "
          "f_s alias into the band\n",
          project.beam->modes.cutoff_factor,
          project.beam->modes.cutoff_factor * project.beam->modes.frequency_of_interest_hz / 1e3);
    }
    fmt::print("controllers resonant low-pass at f_c = {:.6g} Hz, zeta {:.3g}, g_1 = {:.6g}\n",
               bank[0].omega_c / lti::kTwoPi, bank[0].zeta, bank[0].gain);
    PrintDigital(spec.digital);
    const bool base = e.input == digital::ExcitationInput::kBase;
    if (base) {
      const digital::AccelerometerSpec& a = spec.accelerometers;
      fmt::print("excitation  {} at the base, {:g} m/s², {:g}–{:g} Hz, {:g} s\n",
                 digital::ToString(e.kind), e.amplitude_v, e.f_lo_hz, e.f_hi_hz, e.duration_s);
      fmt::print("accel.      {:g} kS/s ({}× f_s), {} bit over {:g}…{:g} V, {:g} mV/(m/s²), {}\n",
                 a.fs_hz(spec.digital.fs_hz) / 1e3, a.rate_multiple, a.adc.bits, a.adc.min_v,
                 a.adc.max_v, 1e3 * a.sensitivity_v_per_ms2,
                 a.oversample > 1
                     ? fmt::format("anti-aliasing filter, plant stepped at {:g} kHz",
                                   a.steps_per_loop_sample() * spec.digital.fs_hz / 1e3)
                     : std::string("no anti-aliasing filter"));
    } else {
      fmt::print("excitation  {} at actuator {}, {:g} V, {:g}–{:g} Hz, {:g} s\n",
                 digital::ToString(e.kind), spec.excitation_cell + 1, e.amplitude_v, e.f_lo_hz,
                 e.f_hi_hz, e.duration_s);
    }
    fmt::print(stderr, "simulating {:g} s of the loop at {:g} Hz …\n", e.duration_s,
               spec.digital.fs_hz);
    const auto start = std::chrono::steady_clock::now();
    const sysid::ExperimentResult r = study::RunSimulation(setup);
    if (!r.stable()) {
      return ReportUnstable(fmt::format(
          "{}: the digital loop is unstable (spectral radius {:.6g}); at a delay of {} sample{} "
          "it is stable only below {:.4g}× the design gains. Lower controller.gain_fraction or "
          "digital.delay_samples.",
          project_path, r.stability.spectral_radius, spec.digital.delay_samples,
          spec.digital.delay_samples == 1 ? "" : "s", r.stability.gain_scale_limit));
    }
    const double wall = SecondsSince(start);
    const int n = setup.loaded.plant.num_cells();
    const int last = spec.excitation_cell == n - 1 ? 1 : n;
    const auto& c = r.end_to_end;
    fmt::print(
        "\nsimulation  {} samples in {:.3f} s of loop time ({:.0f}x real time); {:.3f} s "
        "with estimation and prediction\n",
        r.record.injected.size(), r.record.wall_seconds, r.record.real_time_factor, wall);
    const auto& s = r.record.saturation;
    fmt::print("saturation  {} (ADC {}, controller {}, DAC {}, amplifier {}, accelerometers {})\n",
               s.total(), s.adc, s.controller, s.dac, s.amplifier, s.accelerometer);
    if (s.total() > 0) {
      fmt::print(stderr,
                 "warning: {} samples clipped; the loop is not linear there and the estimate "
                 "departs from the prediction (lower --amplitude)\n",
                 s.total());
    }
    if (!r.quantization.empty()) {
      const study::QuantizationSummary q = study::SummarizeQuantization(r);
      fmt::print("quantization max coefficient error {:.3g}, max pole displacement {:.3g}\n",
                 q.max_coefficient_error, q.max_pole_displacement);
    }
    fmt::print("estimate    Welch H1, {} segments of {} samples, {} window\n", r.estimate.segments,
               spec.welch.segment_length, sysid::ToString(spec.welch.window));
    // With no coherent bin the comparison has no result: its zero RMS error is not one.
    const bool compared = c.coherent_bins > 0;
    if (compared) {
      fmt::print(
          "x{}/x{}       estimated vs digital prediction: RMS {:.3f} dB, max {:.3f} dB over {} "
          "of {} bins ({:.0f} %) with coherence > {:g}\n",
          last, spec.excitation_cell + 1, c.rms_db_error, c.max_db_error, c.coherent_bins,
          c.band_bins, 100 * c.coherent_fraction(), spec.coherence_threshold);
    } else {
      fmt::print(
          "x{}/x{}       estimated vs digital prediction: no bin could be compared (none of {} "
          "has coherence > {:g})\n",
          last, spec.excitation_cell + 1, c.band_bins, spec.coherence_threshold);
    }
    fmt::print("            estimated vs continuous prediction: RMS {:.3f} dB\n",
               r.against_continuous.rms_db_error);
    fmt::print(
        "digital     vs continuous: up to {:.2f} dB (plant sampling {:.2f} dB, delay {:.2f} "
        "dB, left {:.2f} dB)\n",
        r.cost.digital_vs_continuous_db, r.cost.plant_sampling_db, r.cost.delay_effect_db,
        r.cost.digital_vs_delayed_db);
    if (!r.cost.digital_bandgap.bands.empty()) {
      fmt::print(
          "depth       {:.2f} dB at {:.1f} Hz (digital) vs {:.2f} dB at {:.1f} Hz (continuous)\n",
          r.cost.digital_bandgap.depth_db, r.cost.digital_bandgap.f_depth_hz,
          r.cost.continuous_bandgap.depth_db, r.cost.continuous_bandgap.f_depth_hz);
    }
    if (r.tip) {
      const sysid::TipResult& t = *r.tip;
      fmt::print(
          "tip/base    estimated vs digital prediction: RMS {:.3f} dB, max {:.3f} dB over {} of "
          "{} bins ({:.0f} %); vs continuous RMS {:.3f} dB\n",
          t.end_to_end.rms_db_error, t.end_to_end.max_db_error, t.end_to_end.coherent_bins,
          t.end_to_end.band_bins, 100 * t.end_to_end.coherent_fraction(),
          t.against_continuous.rms_db_error);
      if (!t.digital_bandgap.bands.empty()) {
        fmt::print(
            "tip depth   {:.2f} dB at {:.1f} Hz (digital) vs {:.2f} dB at {:.1f} Hz "
            "(continuous)\n",
            t.digital_bandgap.depth_db, t.digital_bandgap.f_depth_hz, t.continuous_bandgap.depth_db,
            t.continuous_bandgap.f_depth_hz);
      }
    }
    fmt::print("gain limit  {} the design gains (digital) vs {} (continuous)\n",
               ScaleLimitText(r.cost.digital_gain_scale_limit, r.cost.digital_limit_status),
               ScaleLimitText(r.cost.continuous_gain_scale_limit, r.cost.continuous_limit_status));
    if (!out_dir.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(out_dir, ec);
      if (ec)
        throw std::invalid_argument(fmt::format("cannot create '{}': {}.", out_dir, ec.message()));
      const std::filesystem::path dir = out_dir;
      io::WriteFileAtomically((dir / "estimated.csv").string(), study::EstimatedCsv(r));
      io::WriteFileAtomically((dir / "predicted.csv").string(), study::PredictedCsv(r));
      if (r.tip) io::WriteFileAtomically((dir / "tip.csv").string(), study::TipCsv(r));
      if (time_series) {
        io::WriteFileAtomically((dir / "time_series.csv").string(),
                                study::TimeSeriesCsv(r.record, base));
      }
      fmt::print("wrote       {}\n", dir.string());
    }
    if (!json_path.empty()) WriteJsonFile(json_path, study::ExperimentJson(r, spec));
    if (!compared) {
      fmt::print(stderr,
                 "metabeam: {}: no bin could be compared: none of the {} bins in {:g}–{:g} Hz has "
                 "coherence > {:g}{}.\n",
                 project_path, c.band_bins, e.f_lo_hz, e.f_hi_hz, spec.coherence_threshold,
                 s.total() > 0 ? fmt::format(" ({} samples clipped: lower --amplitude)", s.total())
                               : std::string(" (raise --duration or the amplitude)"));
      return kExitFailed;
    }
    return kExitOk;
  }

  // "2.41x", or a lower bound when no limit was found.
  static std::string ScaleLimitText(double value, control::GainLimitStatus status) {
    if (status == control::GainLimitStatus::kUnbounded)
      return fmt::format("none found up to {:.4g}x", value);
    return fmt::format("{:.4g}x", value);
  }
};

struct ExportCommand {
  std::string project_path, format = "json", out_path;

  void Add(CLI::App& app, Action& run) {
    CLI::App* cmd = app.add_subcommand(
        "export", "the controller bank for the target: biquad coefficients as JSON or a C header");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    cmd->add_option("--format", format, "json or c-header")->capture_default_str();
    cmd->add_option("--out", out_path, "output file")->required();
    cmd->callback([this, &run] { run = [this] { return Run(); }; });
  }

  int Run() const {
    if (format != "json" && format != "c-header") {
      throw std::invalid_argument(
          fmt::format("--format must be json or c-header; got '{}'.", format));
    }
    const io::Project project = io::ReadProject(project_path);
    CheckOutputs({out_path}, ProjectInputs(project_path, project));
    CheckResources(study::EstimateModel(ProjectSize(project)));
    const study::ProjectPlant loaded = study::LoadProjectPlant(project);
    if (loaded.twin)
      for (const auto& note : loaded.twin->notes) fmt::print(stderr, "note: {}\n", note);
    for (const auto& note : loaded.notes) fmt::print(stderr, "note: {}\n", note);
    const digital::ControllerExport e = study::ExportProjectBank(project, loaded);
    io::WriteFileAtomically(out_path, format == "json" ? digital::ControllerExportJson(e)
                                                       : digital::ControllerExportCHeader(e));
    fmt::print("project     {}\nplant       {}\n", project_path, loaded.description);
    PrintDigital(project.experiment.digital);
    fmt::print("wrote       {} ({} biquads, {})\n", out_path, e.cells.size(), format);
    return kExitOk;
  }
};

}  // namespace

void AddExperimentCommands(CLI::App& app, Action& run) {
  static SimulateCommand simulate;
  static ExportCommand export_command;
  simulate.Add(app, run);
  export_command.Add(app, run);
}

}  // namespace metabeam::cli
