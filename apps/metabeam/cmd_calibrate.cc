// `calibrate`: a beam-model project fitted to a rig's measured open-loop FRFs.

#include <fmt/format.h>

#include <cmath>
#include <string>
#include <vector>

#include "cli_options.h"
#include "cli_output.h"
#include "commands.h"
#include "metabeam/io/atomic_file.h"
#include "metabeam/io/project.h"
#include "metabeam/lti/frequency_grid.h"
#include "metabeam/report/calibration.h"
#include "metabeam/study/calibrate.h"

namespace metabeam::cli {
namespace {

struct CalibrateCommand {
  std::string project_path, measured, free, sensors, actuators, out_path, json_path, date,
      report_dir;
  std::vector<std::string> bounds;
  bool no_modal = false, verbose = false;
  int max_iterations = sysid::CalibrationOptions{}.max_iterations;

  void Add(CLI::App& app, Action& run) {
    CLI::App* cmd = app.add_subcommand(
        "calibrate",
        "fit a beam-model project's uncertain parameters to a rig's measured open-loop FRFs "
        "(model updating) and write the calibrated project");
    cmd->add_option("project", project_path, "project file with a [beam] model (TOML)")->required();
    cmd->add_option("--measured", measured,
                    "the measured open-loop FRF matrix, sensors × actuators: .uff/.unv, .mat or "
                    ".csv")
        ->required();
    std::string defaults;
    for (const std::string& g : sysid::DefaultFreeGroups())
      defaults += (defaults.empty() ? "" : ",") + g;
    cmd->add_option("--free", free,
                    fmt::format("the parameters to fit, by project key, comma separated "
                                "(default: {}; docs/calibration.md lists them all)",
                                defaults));
    cmd->add_option("--bound", bounds,
                    "a parameter's bounds in its file unit, KEY=LO:HI (repeatable), e.g. "
                    "beam.thickness_mm=1.8:2.2");
    cmd->add_option("--sensors", sensors,
                    "the sensor channels in cell order, e.g. Vs1,Vs2,... (default: the file's "
                    "outputs in order)");
    cmd->add_option("--actuators", actuators,
                    "the actuator channels in cell order (default: the file's inputs in order)");
    cmd->add_option("--out", out_path, "the calibrated project file (TOML)")->required();
    cmd->add_option("--json", json_path, "also write the calibration report as JSON");
    cmd->add_option("--report", report_dir,
                    "also write an HTML report into this folder: the FRFs before and after, the "
                    "modes, the MAC matrix, the residual per entry, the parameters and their "
                    "correlation");
    cmd->add_option("--max-iterations", max_iterations, "solver iterations per stage")
        ->capture_default_str();
    cmd->add_flag("--no-modal-stage", no_modal,
                  "skip the first stage that fits the natural frequencies to the measured peaks");
    cmd->add_option("--date", date,
                    "the date written into the calibrated project, YYYY-MM-DD (default: today, "
                    "UTC)");
    cmd->add_flag("--verbose", verbose, "print the solver's iterations");
    cmd->callback([this, &run] { run = [this] { return Run(); }; });
  }

  // The command line that makes this calibration again, every option that changes the result
  // spelled out (the date too).
  std::string Command(const study::CalibrateRequest& request) const {
    auto quote = [](const std::string& a) {
      if (!a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                            "0123456789_-+=.,:/@%") == std::string::npos)
        return a;
      std::string q = "'";
      for (char ch : a) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
      return q + "'";
    };
    std::string cmd =
        "metabeam calibrate " + quote(project_path) + " --measured " + quote(measured);
    if (!free.empty()) cmd += " --free " + quote(free);
    for (const std::string& b : bounds) cmd += " --bound " + quote(b);
    if (!sensors.empty()) cmd += " --sensors " + quote(sensors);
    if (!actuators.empty()) cmd += " --actuators " + quote(actuators);
    if (max_iterations != sysid::CalibrationOptions{}.max_iterations)
      cmd += fmt::format(" --max-iterations {}", max_iterations);
    if (no_modal) cmd += " --no-modal-stage";
    cmd += " --out " + quote(out_path);
    cmd += " --date " + quote(request.date);
    return cmd;
  }

  int Run() const {
    if (max_iterations < 1 || max_iterations > 10000) {
      throw std::invalid_argument(
          fmt::format("--max-iterations must be in 1…10000; got {}.", max_iterations));
    }
    const io::Project project = io::ReadProject(project_path);
    std::vector<std::string> inputs = ProjectInputs(project_path, project);
    inputs.push_back(measured);
    CheckOutputs({out_path, json_path}, inputs);
    std::string plotly_js;
    if (!report_dir.empty()) {
      report::CheckReportDestination(report_dir, inputs, {out_path, json_path});
      plotly_js = report::LoadPlotlyJs();
    }

    study::CalibrateRequest request;
    request.measured = measured;
    request.sensors = ParseNames(sensors);
    request.actuators = ParseNames(actuators);
    request.free = ParseNames(free);
    request.bounds = bounds;
    request.out = out_path;
    request.date = date.empty() ? study::TodayUtc() : date;
    request.command = Command(request);
    request.options.max_iterations = max_iterations;
    request.options.modal_stage = !no_modal;
    request.options.progress = verbose;
    fmt::print(stderr, "calibrating {} against {} …\n", project_path, measured);
    const study::Calibration c = study::CalibrateProject(project, request);
    for (const std::string& note : c.notes) fmt::print(stderr, "note: {}\n", note);
    const sysid::CalibrationResult& r = c.result;

    const auto& f = c.measured.grid();
    fmt::print("project     {}\n", project_path);
    fmt::print("measured    {}: {}×{}, {} points, {:.6g}–{:.6g} Hz\n", measured,
               c.measured.num_outputs(), c.measured.num_inputs(), f.size(), f[0] / lti::kTwoPi,
               f[f.size() - 1] / lti::kTwoPi);
    fmt::print(
        "fit         {} parameters, {} + {} iterations (modal, FRF), {} twin builds, "
        "{:.2f} s: {}\n",
        r.parameters.size(), r.iterations_modal, r.iterations, r.twin_evaluations, r.seconds,
        r.converged ? "converged" : r.termination);
    fmt::print("misfit      RMS log error {:.4g} over {} residuals (cost {:.6g} → {:.6g})\n",
               r.sigma, r.residuals, r.cost_start, r.cost);
    fmt::print("\n{:<34} {:>12} {:>12} {:>12} {:>6}\n", "parameter", "start", "calibrated",
               "± std. unc.", "unit");
    for (size_t k = 0; k < r.parameters.size(); ++k) {
      const sysid::CalibrationParameter& p = r.parameters[k];
      const double scale = std::pow(10.0, p.exponent);
      const double u = r.standard_uncertainty[static_cast<Eigen::Index>(k)];
      fmt::print("{:<34} {:>12.6g} {:>12.6g} {:>12} {:>6}\n", p.key, p.start / scale,
                 r.values[static_cast<Eigen::Index>(k)] / scale,
                 std::isfinite(u) ? fmt::format("{:.3g}", u / scale) : "undetermined", p.unit);
    }
    fmt::print(
        "\nmodes paired with measured peaks (MAC on the sensors):\n{:>5} {:>12} {:>12} "
        "{:>12} {:>8} {:>6}\n",
        "mode", "measured Hz", "start Hz", "calibrated", "error %", "MAC");
    for (const sysid::ModePair& m : r.pairs) {
      double start_hz = NAN;
      if (m.mode - 1 < c.start_twin->frequencies_hz.size())
        start_hz = c.start_twin->frequencies_hz(m.mode - 1);
      fmt::print("{:>5} {:>12.6g} {:>12.6g} {:>12.6g} {:>+8.3f} {:>6.3f}\n", m.mode, m.measured_hz,
                 start_hz, m.model_hz, 100 * (m.model_hz / m.measured_hz - 1), m.mac);
    }
    for (const std::string& w : r.warnings) fmt::print("warning     {}\n", w);

    // The report folder first (built whole and swapped in at once): if it fails, neither the
    // project nor the JSON has been written.
    if (!report_dir.empty()) {
      const report::WrittenReport written =
          report::WriteCalibrationReport(c, request, report_dir, plotly_js, inputs);
      fmt::print("wrote       {}/report.html ({} files)\n", written.dir, written.files.size());
    }
    io::WriteFileAtomically(out_path, c.text);
    fmt::print("wrote       {}\n", out_path);
    if (!json_path.empty()) {
      WriteJsonFile(json_path, study::CalibrationJson(c, request));
      fmt::print("wrote       {}\n", json_path);
    }
    return kExitOk;
  }
};

}  // namespace

void AddCalibrateCommand(CLI::App& app, Action& run) {
  static CalibrateCommand calibrate;
  calibrate.Add(app, run);
}

}  // namespace metabeam::cli
