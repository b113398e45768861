#include "commands.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/analysis/design.h"
#include "metabeam/analysis/design_analysis.h"
#include "metabeam/analysis/sweep.h"
#include "metabeam/beam/twin.h"
#include "metabeam/control/controller_bank.h"
#include "metabeam/control/resonant_bank.h"
#include "metabeam/control/stability.h"
#include "metabeam/digital/export.h"
#include "metabeam/digital/sampled_loop.h"
#include "metabeam/io/atomic_file.h"
#include "metabeam/io/frf_csv.h"
#include "metabeam/io/frf_file.h"
#include "metabeam/io/plant_json.h"
#include "metabeam/io/project.h"
#include "metabeam/io/transmissibility_csv.h"
#include "metabeam/lti/frequency_grid.h"
#include "metabeam/report/report.h"
#include "metabeam/sysid/experiment.h"
#include "metabeam/sysid/quasi_static.h"
#include "metabeam/sysid/vector_fit.h"

namespace metabeam::cli {
namespace {

using nlohmann::json;

// ---- option parsing -------------------------------------------------------------------------

double ParseNumber(const std::string& text, const std::string& option) {
  size_t used = 0;
  double value = 0.0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(value)) {
    throw std::invalid_argument(fmt::format("{} must be a finite number; got '{}'.", option, text));
  }
  return value;
}

// "a" or "a,b,c": one value for every cell, or one per cell.
std::vector<double> ParseList(const std::string& text, const std::string& option) {
  if (text.empty() || text.back() == ',') {
    throw std::invalid_argument(fmt::format(
        "{} must be a number or a comma-separated list of numbers; got '{}'.", option, text));
  }
  std::vector<double> values;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) values.push_back(ParseNumber(item, option));
  return values;
}

std::vector<double> PerCell(const std::vector<double>& values, int n, const std::string& option) {
  if (values.size() == 1) return std::vector<double>(n, values[0]);
  if (static_cast<int>(values.size()) != n) {
    throw std::invalid_argument(fmt::format("{} must give one value or one per cell ({}); got {}.",
                                            option, n, values.size()));
  }
  return values;
}

lti::FrequencyGrid ParseGridHz(const std::string& text, bool log) {
  std::vector<std::string> parts;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ':')) parts.push_back(item);
  if (parts.size() != 3) {
    throw std::invalid_argument(
        fmt::format("--f-hz must be START:STOP:COUNT (e.g. 1:2000:4000); got '{}'.", text));
  }
  const double start = ParseNumber(parts[0], "--f-hz START");
  const double stop = ParseNumber(parts[1], "--f-hz STOP");
  const double count = ParseNumber(parts[2], "--f-hz COUNT");
  if (count != std::floor(count) || count < 2 || count > 1e7) {
    throw std::invalid_argument(
        fmt::format("--f-hz COUNT must be an integer in [2, 10000000]; got '{}'.", parts[2]));
  }
  if (!(start >= 0.0) || !(stop > start) || (log && !(start > 0.0))) {
    throw std::invalid_argument(
        fmt::format("--f-hz must satisfy {} START < STOP; got START = {}, STOP = {}.",
                    log ? "0 <" : "0 <=", start, stop));
  }
  return log ? lti::FrequencyGrid::LogarithmicHz(start, stop, static_cast<int>(count))
             : lti::FrequencyGrid::LinearHz(start, stop, static_cast<int>(count));
}

// The controller options shared by `transmissibility` and `stability`.
struct ControllerOptions {
  std::string gain, zeta, sign = "auto";
  double fc_hz = 0.0;

  void Add(CLI::App* cmd) {
    cmd->add_option("--gain", gain, "controller gain g (V/V): one value, or one per cell a,b,c")
        ->required();
    cmd->add_option("--zeta", zeta, "controller damping ζ: one value, or one per cell")->required();
    cmd->add_option("--fc-hz", fc_hz, "targeted frequency f_c (Hz)")->required();
    cmd->add_option("--sign", sign,
                    "loop sign σ: auto (σ_i = −sign G_ii^qs), +1, −1, or one per cell")
        ->capture_default_str();
  }

  control::ControllerBank Build(const lti::Plant& plant) const {
    const int n = plant.num_cells();
    if (!(fc_hz > 0.0) || !std::isfinite(fc_hz)) {
      throw std::invalid_argument(fmt::format("--fc-hz must be > 0; got {}.", fc_hz));
    }
    const std::vector<double> g = PerCell(ParseList(gain, "--gain"), n, "--gain");
    const std::vector<double> z = PerCell(ParseList(zeta, "--zeta"), n, "--zeta");
    std::vector<double> s;
    if (sign == "auto") {
      const Eigen::VectorXd rule = control::DefaultSigns(plant);
      s.assign(rule.data(), rule.data() + n);
    } else {
      s = PerCell(ParseList(sign, "--sign"), n, "--sign");
    }
    std::vector<control::ResonantLowPass> laws;
    for (int i = 0; i < n; ++i) {
      if (g[i] < 0.0)
        throw std::invalid_argument(fmt::format("--gain must be >= 0; got {}.", g[i]));
      if (!(z[i] > 0.0))
        throw std::invalid_argument(fmt::format("--zeta must be > 0; got {}.", z[i]));
      if (s[i] != 1.0 && s[i] != -1.0) {
        throw std::invalid_argument(fmt::format("--sign must be auto, 1 or -1; got {}.", s[i]));
      }
      laws.push_back({s[i], g[i], z[i], lti::kTwoPi * fc_hz});
    }
    return control::ControllerBank::PerCell(std::move(laws));
  }
};

// ---- projects -------------------------------------------------------------------------------

// Creates the output folder `path` (and its parents). @throws std::invalid_argument if it cannot.
std::filesystem::path CreateOutputDir(const std::string& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) throw std::invalid_argument(fmt::format("cannot create '{}': {}.", path, ec.message()));
  return path;
}

// The plant a project describes: read from its plant file, or built from its beam model.
struct ProjectPlant {
  lti::Plant plant;
  std::optional<beam::Twin> twin;
  std::string description;  // for the "plant" line of reports and the summary
};

// BuildTwin with errors about the model (e.g. more modes than the mesh has DOFs) prefixed
// with the project file, and its notes on stderr.
beam::Twin BuildProjectTwin(const io::Project& project) {
  try {
    beam::Twin twin = beam::BuildTwin(*project.beam);
    for (const auto& note : twin.notes) fmt::print(stderr, "note: {}\n", note);
    return twin;
  } catch (const beam::SpecError& e) {
    throw std::invalid_argument(fmt::format("{}: {}", project.path, e.what()));
  }
}

ProjectPlant LoadPlant(const io::Project& project) {
  if (project.beam) {
    beam::Twin twin = BuildProjectTwin(project);
    const std::string description =
        fmt::format("beam model: {} cells, {} modes ({:.4g}–{:.4g} Hz), {} DOFs",
                    twin.spec.num_cells(), twin.mechanical.num_modes(), twin.frequencies_hz(0),
                    twin.frequencies_hz(twin.frequencies_hz.size() - 1), twin.num_dofs);
    lti::Plant plant = twin.plant;
    return {std::move(plant), std::move(twin), description};
  }
  return {io::ReadPlantJson(project.plant_file), std::nullopt, project.plant_file};
}

// ---- output helpers -------------------------------------------------------------------------

std::string FormatPole(const std::complex<double>& p) {
  const double wn = std::abs(p);
  return fmt::format("{:>14.6g} {:>+14.6g}j   {:>10.4g} Hz   zeta {:>9.3g}", p.real(), p.imag(),
                     std::abs(p.imag()) / lti::kTwoPi, wn > 0.0 ? -p.real() / wn : 0.0);
}

json PolesJson(const Eigen::VectorXcd& poles) {
  json out = json::array();
  for (const auto& p : poles) out.push_back({p.real(), p.imag()});
  return out;
}

json VectorJson(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

// The gain scale limit, or null where there is none (unstable open loop, all gains 0). For
// kUnbounded it is the largest scale tried, a lower bound on the limit.
json GainScaleJson(const control::GainLimit& limit) {
  const bool none = limit.status == control::GainLimitStatus::kUnstableAtZero ||
                    limit.status == control::GainLimitStatus::kZeroGains;
  return none ? json(nullptr) : json(limit.scale_limit);
}

std::string GainLimitLine(const control::GainLimit& limit) {
  std::string line;
  switch (limit.status) {
    case control::GainLimitStatus::kUnstableAtZero:
      return "gain limit: none (the open loop is unstable)";
    case control::GainLimitStatus::kZeroGains:
      line = "gain limit: not searched (every gain is 0)";
      break;
    case control::GainLimitStatus::kUnbounded:
      line = fmt::format("gain limit: none found up to {:.3g}× the given gains", limit.scale_limit);
      break;
    case control::GainLimitStatus::kFound:
      line = fmt::format("gain limit: {:.6g}× the given gains", limit.scale_limit);
      if (limit.identical_gains) line += fmt::format(" (g = {:.6g})", limit.gain_limit);
      break;
  }
  if (limit.qs_limit.size() > 0) {
    line += fmt::format("; quasi-static limit 1/|G_ii^qs| = {:.6g}", limit.qs_limit.minCoeff());
  } else {
    line += "; no quasi-static limit (G(0) undefined)";
  }
  return line;
}

// An unstable design is a request the loop cannot answer with a steady state: bad input.
void RequireStable(const control::StabilityReport& report) {
  if (!report.stable) {
    throw std::invalid_argument(fmt::format(
        "the closed loop is {}; an unstable loop has no steady-state transmissibility (lower "
        "--gain or flip --sign).",
        report.message));
  }
}

// ---- transmissibility -----------------------------------------------------------------------

struct TransmissibilityCommand {
  std::string plant_path, f_hz, out, method = "full";
  ControllerOptions controller;
  int cell = 1, ratio = 0;
  bool log = false;

  void Add(CLI::App& app, std::function<void()>& run) {
    CLI::App* cmd = app.add_subcommand(
        "transmissibility", "open- and closed-loop x_K/x_J of a plant file, written as CSV");
    cmd->add_option("--plant", plant_path, "plant JSON file (metabeam.statespace/1)")->required();
    controller.Add(cmd);
    cmd->add_option("--cell", cell, "excited cell J (1-based)")->capture_default_str();
    cmd->add_option("--ratio", ratio, "sensor K of x_K/x_J (default: the last cell, x_n/x_J)");
    cmd->add_option("--f-hz", f_hz, "frequency grid START:STOP:COUNT in Hz")->required();
    cmd->add_flag("--log", log, "logarithmic grid (default linear)");
    cmd->add_option("--method", method, "full (LU solve) or block (block elimination)")
        ->capture_default_str();
    cmd->add_option("--out", out, "CSV file to write: f_hz,ol_re,ol_im,cl_re,cl_im")->required();
    cmd->callback([this, &run] { run = [this] { Run(); }; });
  }

  void Run() const {
    const lti::Plant plant = io::ReadPlantJson(plant_path);
    const int n = plant.num_cells();
    if (cell < 1 || cell > n) {
      throw std::invalid_argument(fmt::format("--cell must be in 1…{}; got {}.", n, cell));
    }
    const int k = ratio == 0 ? n : ratio;
    if (k < 1 || k > n)
      throw std::invalid_argument(fmt::format("--ratio must be in 1…{}; got {}.", n, k));
    const auto method_enum = analysis::ClosedLoopMethodFromString(method);
    const lti::FrequencyGrid grid = ParseGridHz(f_hz, log);
    const control::ControllerBank bank = controller.Build(plant);
    const control::StabilityReport report = control::AnalyzeStability(plant, bank);
    const control::GainLimit limit = control::FindGainLimit(plant, bank);
    fmt::print("verdict: {}\n{}\n", report.message, GainLimitLine(limit));
    RequireStable(report);
    const lti::FrequencyResponse G = plant.LoopResponse(grid);
    const auto ol = analysis::OpenLoopTransmissibility(G, cell - 1);
    const auto cl = analysis::ClosedLoopTransmissibility(G, bank, cell - 1, method_enum);
    io::WriteFileAtomically(out, io::FormatTransmissibilityCsv(ol, cl, k - 1));
    fmt::print("wrote {}: x{}/x{} at {} frequencies ({:.6g}–{:.6g} Hz)\n", out, k, cell,
               grid.size(), grid[0] / lti::kTwoPi, grid[grid.size() - 1] / lti::kTwoPi);
  }
};

// ---- stability ------------------------------------------------------------------------------

struct StabilityCommand {
  std::string plant_path, json_path;
  ControllerOptions controller;
  int poles = 8;

  void Add(CLI::App& app, std::function<void()>& run) {
    CLI::App* cmd = app.add_subcommand(
        "stability", "closed-loop poles, verdict and the largest stable gain of a plant file");
    cmd->add_option("--plant", plant_path, "plant JSON file (metabeam.statespace/1)")->required();
    controller.Add(cmd);
    cmd->add_option("--poles", poles, "how many poles nearest the imaginary axis to print")
        ->capture_default_str();
    cmd->add_option("--json", json_path, "also write the results as JSON");
    cmd->callback([this, &run] { run = [this] { Run(); }; });
  }

  void Run() const {
    if (poles < 0) throw std::invalid_argument(fmt::format("--poles must be >= 0; got {}.", poles));
    const lti::Plant plant = io::ReadPlantJson(plant_path);
    const control::ControllerBank bank = controller.Build(plant);
    const control::StabilityReport report = control::AnalyzeStability(plant, bank);
    const control::GainLimit limit = control::FindGainLimit(plant, bank);
    fmt::print("verdict: {}\n", report.message);
    const int shown = std::min<int>(poles, static_cast<int>(report.poles.size()));
    fmt::print("closed-loop poles with the largest real parts ({} of {}):\n", shown,
               report.poles.size());
    fmt::print("{:>14} {:>15}    {:>13}   {:>14}\n", "Re (1/s)", "Im (rad/s)", "frequency",
               "damping");
    for (int i = 0; i < shown; ++i) fmt::print("{}\n", FormatPole(report.poles[i]));
    fmt::print("{}\n", GainLimitLine(limit));
    fmt::print("quasi-static gains G_ii^qs (V/V):");
    for (Eigen::Index i = 0; i < limit.qs_gain.size(); ++i) fmt::print(" {:.6g}", limit.qs_gain[i]);
    fmt::print("\n");
    if (!json_path.empty()) {
      json j;
      j["stable"] = report.stable;
      j["gain_limit_status"] = control::ToString(limit.status);
      j["gain_scale_limit"] = GainScaleJson(limit);
      j["gain_limit"] = limit.status == control::GainLimitStatus::kFound && limit.identical_gains
                            ? json(limit.gain_limit)
                            : json(nullptr);
      j["qs_gain"] = VectorJson(limit.qs_gain);
      j["qs_limit"] = VectorJson(limit.qs_limit);
      j["poles"] = PolesJson(report.poles);
      j["unstable_poles"] = json::array();
      for (const auto& p : report.unstable_poles)
        j["unstable_poles"].push_back({p.real(), p.imag()});
      io::WriteFileAtomically(json_path, j.dump(2) + "\n");
    }
  }
};

// ---- run ------------------------------------------------------------------------------------

struct RunCommand {
  std::string project_path, out_dir, json_path;
  bool no_experiment = false;

  void Add(CLI::App& app, std::function<void()>& run) {
    CLI::App* cmd = app.add_subcommand(
        "run",
        "the main job: a project file analysed end to end, into a report with its figures and "
        "data");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    cmd->add_option("--out", out_dir,
                    "folder for report.html, summary.json, the figures' data (CSV, data.mat), "
                    "plant.json and the controller bank (default: out/<project name>)");
    cmd->add_option("--json", json_path, "also write the summary as JSON to this file");
    cmd->add_flag("--no-experiment", no_experiment, "skip the sampled-data experiment");
    cmd->callback([this, &run] { run = [this] { Run(); }; });
  }

  void Run() const {
    const auto start = std::chrono::steady_clock::now();
    const io::Project project = io::ReadProject(project_path);
    // Before any work: the report cannot be written without it.
    const std::string plotly = report::LoadPlotlyJs();
    report::StudyOptions options;
    options.experiment = !no_experiment;
    const int stages = 4 + (options.experiment ? 1 : 0);
    int stage = 0;
    options.progress = [&](const std::string& what) {
      fmt::print(stderr, "[{}/{}] {} …\n", ++stage, stages + 1, what);
    };
    const std::string dir =
        out_dir.empty()
            ? (std::filesystem::path("out") / std::filesystem::path(project_path).stem()).string()
            : out_dir;
    report::CheckReportDestination(dir);
    const report::Study s = report::RunStudy(project, options);
    if (s.twin)
      for (const auto& note : s.twin->notes) fmt::print(stderr, "note: {}\n", note);
    fmt::print(stderr, "[{}/{}] report …\n", ++stage, stages + 1);
    const report::WrittenReport written = report::WriteReport(s, dir, plotly);
    PrintRunSummary(s);
    if (!json_path.empty()) io::WriteFileAtomically(json_path, written.summary.dump(2) + "\n");
    const double total =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    fmt::print("report      {}/report.html ({} files)\n", written.dir, written.files.size());
    fmt::print("time        {:.2f} s:", total);
    for (const auto& t : s.timings) fmt::print(" {} {:.3f} s;", t.stage, t.seconds);
    fmt::print(" report {:.3f} s\n", written.seconds);
  }

  void PrintRunSummary(const report::Study& s) const {
    const int n = s.plant.num_cells();
    const auto& spec = s.project.controller.bank;
    const auto& ac = s.project.analysis;
    fmt::print("project     {}\n", project_path);
    fmt::print("plant       {}; {} states{}\n", s.plant_description,
               s.plant.state_space().num_states(), s.twin ? " with the electrical chain" : "");
    fmt::print("modes       {} from {:.4g} to {:.4g} Hz\n", s.mode_hz.size(),
               s.mode_hz.size() ? s.mode_hz(0) : 0.0,
               s.mode_hz.size() ? s.mode_hz(s.mode_hz.size() - 1) : 0.0);
    std::vector<double> gains;
    for (const auto& law : s.bank.laws()) gains.push_back(law.gain);
    const auto [g_min, g_max] = std::minmax_element(gains.begin(), gains.end());
    fmt::print("controller  resonant low-pass, f_c = {:.6g} Hz, zeta = {:.3g}, ", spec.fc_hz,
               spec.zeta);
    if (spec.gain) {
      fmt::print("g = {:.6g}", *spec.gain);
    } else {
      fmt::print("g_i = {:.3g}/|G_ii^qs| ({:.6g}…{:.6g})", spec.gain_fraction, *g_min, *g_max);
    }
    fmt::print(", sign {}\n",
               spec.sign ? fmt::format("{:+g}", *spec.sign) : std::string("auto (-sign G_ii^qs)"));
    fmt::print("verdict     {}\n", s.baseline.stability.message);
    fmt::print("            {}\n", GainLimitLine(s.baseline.limit));
    const std::string ratio = fmt::format("x{}/x{}", n, ac.excitation);
    if (s.baseline.has_response) {
      const auto& m = s.baseline.summary;
      fmt::print(
          "{:<11} depth {:.2f} dB at {:.1f} Hz (window {:.0f}–{:.0f} Hz); mean {:.2f} dB "
          "over {:.0f}–{:.0f} Hz\n",
          ratio, m.depth_db, m.f_depth_hz, ac.window_lo * spec.fc_hz, ac.window_hi * spec.fc_hz,
          m.mean_db, m.band_lo_hz, m.band_hi_hz);
    } else {
      fmt::print("{:<11} no bandgap: the loop is unstable\n", ratio);
    }
    for (const report::TargetStudy& t : s.targets) {
      if (!t.stable) {
        fmt::print("target      {:g} Hz: no stable design ({})\n", t.fc_hz, t.message);
        continue;
      }
      const analysis::BandgapMetrics& m = t.design.result.strain;
      const double threshold = report::BandThreshold(ac.thresholds_db);
      std::string band = fmt::format("no {:g} dB band", threshold);
      for (const analysis::Band& b : m.bands) {
        if (!b.found || b.threshold_db != threshold) continue;
        band = fmt::format("{:g} dB band {:.1f}–{:.1f} Hz{}", b.threshold_db, b.f_lo_hz, b.f_hi_hz,
                           b.valid() ? "" : " (not valid)");
      }
      fmt::print(
          "target      {:g} Hz: zeta {:.3g}{}, g {:.4g} ({:.2f} of the limit); depth {:.2f} dB at "
          "{:.1f} Hz; {}; mean {:.2f} dB over {:.0f}–{:.0f} Hz\n",
          t.fc_hz, t.design.zeta, t.zeta_at_bound ? " (search bound)" : "", t.design.gains(0),
          t.design.margin, m.depth_db, m.f_depth_hz, band, t.design.mean_db, t.design.band_lo_hz,
          t.design.band_hi_hz);
    }
    if (s.experiment && s.experiment->stable()) {
      const auto& e = *s.experiment;
      fmt::print(
          "experiment  estimated vs digital prediction: RMS {:.3f} dB, max {:.3f} dB over {:.0f} % "
          "of bins; digital depth {:.2f} dB vs continuous {:.2f} dB\n",
          e.end_to_end.rms_db_error, e.end_to_end.max_db_error,
          100.0 * e.end_to_end.coherent_fraction(), e.cost.digital_bandgap.depth_db,
          e.cost.continuous_bandgap.depth_db);
    } else {
      fmt::print("experiment  {}\n", s.experiment_message);
    }
  }
};

// ---- modes and model ------------------------------------------------------------------------

json MatrixRowsJson(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    json row = json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(row);
  }
  return rows;
}

// The results both `modes` and `model` write with --json.
json ModesJson(const beam::Twin& twin) {
  json j;
  j["cells"] = twin.spec.num_cells();
  std::vector<double> centers_mm;
  for (double c : twin.spec.cell_centers) centers_mm.push_back(c * 1e3);
  j["centers_mm"] = centers_mm;
  j["num_dofs"] = twin.num_dofs;
  j["frequencies_hz"] = VectorJson(twin.frequencies_hz);
  j["damping"] = VectorJson(twin.damping);
  j["qs_gain"] = MatrixRowsJson(twin.quasi_static_gain);
  j["mechanical_static_gain_c_per_v"] = MatrixRowsJson(twin.mechanical_static_gain);
  j["slope_difference"] = MatrixRowsJson(twin.slope_difference);
  j["patch_capacitance_f"] = twin.patch_capacitance;
  j["sensor"] = {{"passband_gain_v_per_c", twin.sensor.passband_gain()},
                 {"high_pass_corner_hz", twin.sensor.high_pass_corner_hz()},
                 {"low_pass_corner_hz", twin.sensor.low_pass_corner_hz()}};
  j["actuator_gain"] = twin.actuator_gain;
  return j;
}

// The n×n quasi-static loop gain as a table, with its collocated range and largest cross-gain.
void PrintQuasiStaticGain(const Eigen::MatrixXd& qs) {
  const auto n = qs.rows();
  fmt::print("\nquasi-static loop gain G^qs (V/V; row = sensor i, column = actuator j):\n");
  fmt::print("{:>7}", "");
  for (Eigen::Index j = 1; j <= n; ++j) fmt::print(" {:>10}", fmt::format("Va{}", j));
  fmt::print("\n");
  for (Eigen::Index i = 0; i < n; ++i) {
    fmt::print("{:>7}", fmt::format("Vs{}", i + 1));
    for (Eigen::Index j = 0; j < n; ++j) fmt::print(" {:>+10.3e}", qs(i, j));
    fmt::print("\n");
  }
  const Eigen::VectorXd diag = qs.diagonal();
  double cross = 0.0;
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j)
      if (i != j) cross = std::max(cross, std::abs(qs(i, j)));
  fmt::print(
      "collocated G_ii^qs {:.6g}…{:.6g} V/V; largest cross-gain |G_ij^qs| {:.3g} "
      "({:.2g} of the collocated)\n",
      diag.minCoeff(), diag.maxCoeff(), cross, cross / diag.cwiseAbs().maxCoeff());
}

// The poles of a plant file as modes: one line per oscillatory pair (positive imaginary part)
// or real pole, sorted by natural frequency.
struct PlantMode {
  double f_hz, zeta;
  bool oscillatory;
};

// The poles as report::PolesAsModes lists them; a real pole has |ζ| = 1.
std::vector<PlantMode> PlantModes(const lti::Plant& plant) {
  Eigen::VectorXd f, zeta;
  report::PolesAsModes(plant.state_space().Poles(), &f, &zeta);
  std::vector<PlantMode> modes;
  for (Eigen::Index k = 0; k < f.size(); ++k)
    modes.push_back({f(k), zeta(k), std::abs(zeta(k)) < 1.0 - 1e-12});
  return modes;
}

void PrintPlantModes(const lti::Plant& plant, const std::string& path) {
  const lti::StateSpace& ss = plant.state_space();
  fmt::print("plant       {}: {} states, {} inputs, {} outputs, {} cells\n", path, ss.num_states(),
             ss.num_inputs(), ss.num_outputs(), plant.num_cells());
  const auto modes = PlantModes(plant);
  fmt::print("\npoles of the plant as modes (slope differences need a beam model):\n");
  fmt::print("{:>5} {:>11} {:>10}  {}\n", "pole", "f (Hz)", "zeta", "kind");
  for (std::size_t r = 0; r < modes.size(); ++r) {
    fmt::print("{:>5} {:>11.6g} {:>10.4g}  {}\n", r + 1, modes[r].f_hz, modes[r].zeta,
               modes[r].oscillatory ? "pair" : "real");
  }
  PrintQuasiStaticGain(plant.QuasiStaticLoopGain());
  if (plant.declared_quasi_static_gain()) fmt::print("(G^qs as declared in the plant file)\n");
}

json PlantModesJson(const lti::Plant& plant, const std::string& path) {
  json j;
  j["plant_file"] = path;
  j["cells"] = plant.num_cells();
  j["num_states"] = plant.state_space().num_states();
  json f = json::array(), zeta = json::array(), kind = json::array();
  for (const auto& m : PlantModes(plant)) {
    f.push_back(m.f_hz);
    zeta.push_back(m.zeta);
    kind.push_back(m.oscillatory ? "pair" : "real");
  }
  j["frequencies_hz"] = f;
  j["damping"] = zeta;
  j["kind"] = kind;
  j["qs_gain"] = MatrixRowsJson(plant.QuasiStaticLoopGain());
  j["qs_gain_declared"] = plant.declared_quasi_static_gain().has_value();
  return j;
}

void PrintModelLine(const beam::Twin& twin) {
  const bool charge = twin.spec.electrical.sensing == beam::Sensing::kChargeAmplifier;
  fmt::print("model       {} cells, {} nodes, {} DOFs, {} modes kept\n", twin.spec.num_cells(),
             twin.num_nodes, twin.num_dofs, twin.mechanical.num_modes());
  fmt::print("electrical  {}: pass-band gain {:.6g} V/C, high-pass corner {:.4g} Hz",
             charge ? "charge amplifier" : "voltage mode", twin.sensor.passband_gain(),
             twin.sensor.high_pass_corner_hz());
  if (twin.sensor.low_pass_corner_hz() > 0.0)
    fmt::print(", low-pass corner {:.4g} Hz", twin.sensor.low_pass_corner_hz());
  fmt::print("; C_p = {:.4g} nF; actuator amplifier {:.6g} V/V\n", twin.patch_capacitance * 1e9,
             twin.actuator_gain);
}

struct ModesCommand {
  std::string project_path, json_path;

  void Add(CLI::App& app, std::function<void()>& run) {
    CLI::App* cmd = app.add_subcommand(
        "modes",
        "natural frequencies, damping, modal slope differences and quasi-static gains "
        "of a project's beam model (poles and gains of a plant file)");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    cmd->add_option("--json", json_path, "also write the results as JSON");
    cmd->callback([this, &run] { run = [this] { Run(); }; });
  }

  void Run() const {
    const io::Project project = io::ReadProject(project_path);
    if (!project.beam) {
      // A plant file (e.g. identified from measured FRFs): its poles and quasi-static gain;
      // slope differences need the mode shapes of a beam model.
      const lti::Plant plant = io::ReadPlantJson(project.plant_file);
      fmt::print("project     {}\n", project_path);
      PrintPlantModes(plant, project.plant_file);
      if (!json_path.empty())
        io::WriteFileAtomically(json_path,
                                PlantModesJson(plant, project.plant_file).dump(2) + "\n");
      return;
    }
    const beam::Twin twin = BuildProjectTwin(project);
    const int n = twin.spec.num_cells();
    fmt::print("project     {}\n", project_path);
    PrintModelLine(twin);
    fmt::print(
        "\nmodes, and the slope difference each (mass-normalized) mode imposes across each "
        "cell's ceramic (rad/kg^0.5):\n");
    fmt::print("{:>5} {:>11} {:>8} ", "mode", "f (Hz)", "zeta");
    for (int i = 1; i <= n; ++i) fmt::print(" {:>10}", fmt::format("cell {}", i));
    fmt::print("\n");
    for (int r = 0; r < twin.mechanical.num_modes(); ++r) {
      fmt::print("{:>5} {:>11.6g} {:>8.4g} ", r + 1, twin.frequencies_hz(r), twin.damping(r));
      for (int i = 0; i < n; ++i) fmt::print(" {:>+10.3e}", twin.slope_difference(r, i));
      fmt::print("\n");
    }
    PrintQuasiStaticGain(twin.quasi_static_gain);
    if (!json_path.empty()) io::WriteFileAtomically(json_path, ModesJson(twin).dump(2) + "\n");
  }
};

struct ModelCommand {
  std::string project_path, out, f_hz, json_path;
  bool log = false;

  void Add(CLI::App& app, std::function<void()>& run) {
    CLI::App* cmd = app.add_subcommand(
        "model",
        "build a project's beam model (or read its plant file) and write it as a plant file, "
        "or its frequency response as CSV");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    cmd->add_option("--out", out,
                    "file to write: the plant JSON (metabeam.statespace/1), or with --f-hz the "
                    "frequency response of all channels as CSV")
        ->required();
    cmd->add_option("--f-hz", f_hz, "frequency grid START:STOP:COUNT in Hz: write the response");
    cmd->add_flag("--log", log, "logarithmic grid (default linear)");
    cmd->add_option("--json", json_path, "also write the modes and gains as JSON");
    cmd->callback([this, &run] { run = [this] { Run(); }; });
  }

  void Run() const {
    const io::Project project = io::ReadProject(project_path);
    if (f_hz.empty() && log) throw std::invalid_argument("--log needs --f-hz.");
    const ProjectPlant loaded = LoadPlant(project);
    fmt::print("project     {}\n", project_path);
    if (loaded.twin)
      PrintModelLine(*loaded.twin);
    else
      fmt::print("plant       {}\n", loaded.description);
    const lti::Plant& plant = loaded.plant;
    const lti::StateSpace& ss = plant.state_space();
    if (f_hz.empty()) {
      io::WritePlantJson(plant, out);
      fmt::print("wrote       {}: {} states, {} inputs, {} outputs, with G^qs\n", out,
                 ss.num_states(), ss.num_inputs(), ss.num_outputs());
    } else {
      const lti::FrequencyGrid grid = ParseGridHz(f_hz, log);
      io::WriteFileAtomically(out, io::FormatFrfCsv(plant.FullResponse(grid)));
      fmt::print("wrote       {}: {} × {} channels at {} frequencies ({:.6g}–{:.6g} Hz)\n", out,
                 ss.num_outputs(), ss.num_inputs(), grid.size(), grid[0] / lti::kTwoPi,
                 grid[grid.size() - 1] / lti::kTwoPi);
    }
    if (!json_path.empty()) {
      const json j =
          loaded.twin ? ModesJson(*loaded.twin) : PlantModesJson(plant, project.plant_file);
      io::WriteFileAtomically(json_path, j.dump(2) + "\n");
    }
  }
};

// ---- design, sweep, cells --------------------------------------------------------------------

// "A:B:N" (N points from A to B, linear) or "a,b,c".
std::vector<double> ParseValues(const std::string& text, const std::string& option) {
  if (text.find(':') == std::string::npos) return ParseList(text, option);
  std::vector<std::string> parts;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ':')) parts.push_back(item);
  if (parts.size() != 3) {
    throw std::invalid_argument(
        fmt::format("{} must be A:B:N or a comma-separated list; got '{}'.", option, text));
  }
  const double a = ParseNumber(parts[0], option + " A"), b = ParseNumber(parts[1], option + " B");
  const double count = ParseNumber(parts[2], option + " N");
  if (count != std::floor(count) || count < 1 || count > 1e6) {
    throw std::invalid_argument(
        fmt::format("{} N must be an integer in [1, 1000000]; got '{}'.", option, parts[2]));
  }
  const int N = static_cast<int>(count);
  std::vector<double> values;
  for (int k = 0; k < N; ++k) values.push_back(N == 1 ? a : a + (b - a) * k / (N - 1));
  return values;
}

// The project's plant, grid, excitation, signs and metric options, shared by design/sweep/cells.
struct DesignContext {
  io::Project project;
  ProjectPlant loaded;
  std::unique_ptr<analysis::DesignEvaluator> evaluator;
  Eigen::VectorXd signs;
  analysis::BandgapOptions bandgap;

  explicit DesignContext(const std::string& path)
      : project(io::ReadProject(path)), loaded(LoadPlant(project)) {
    const auto& ac = project.analysis;
    const int n = loaded.plant.num_cells();
    if (ac.excitation >= n) {
      throw std::invalid_argument(
          fmt::format("{}: analysis.excitation must be a cell in 1…{} (not the last); got {}.",
                      path, n - 1, ac.excitation));
    }
    evaluator = std::make_unique<analysis::DesignEvaluator>(loaded.plant, io::AnalysisGrid(ac),
                                                            ac.excitation - 1);
    const control::ResonantBankSpec& c = project.controller.bank;
    if (!c.signs.empty()) {
      if (static_cast<int>(c.signs.size()) != n) {
        throw std::invalid_argument(
            fmt::format("{}: controller.sign must have one entry per cell ({}); got {}.", path, n,
                        c.signs.size()));
      }
      signs = Eigen::Map<const Eigen::VectorXd>(c.signs.data(), n);
    } else if (c.sign) {
      signs = Eigen::VectorXd::Constant(n, *c.sign);
    } else {
      signs = control::DefaultSigns(loaded.plant);
    }
    bandgap = io::BandgapOptionsFor(ac, c.fc_hz);
  }
};

void PrintBandgap(const char* label, const analysis::BandgapMetrics& m) {
  fmt::print("{:<6} depth {:.2f} dB at {:.1f} Hz\n", label, m.depth_db, m.f_depth_hz);
  for (const analysis::Band& b : m.bands) {
    if (!b.found) {
      fmt::print("       {:>4.1f} dB band: none (the depth does not reach -{:.1f} dB)\n",
                 b.threshold_db, b.threshold_db);
      continue;
    }
    fmt::print(
        "       {:>4.1f} dB band {:.1f}{}–{:.1f}{} Hz (width {:.3f} f_c), mean {:.2f} dB, "
        "spillover "
        "{:+.2f} dB at {:.1f} Hz{}\n",
        b.threshold_db, b.f_lo_hz, b.open_lo ? "(grid start)" : "", b.f_hi_hz,
        b.open_hi ? "(grid end)" : "", b.rel_width, b.mean_db, b.spillover_db, b.f_spillover_hz,
        b.valid()
            ? ""
            : fmt::format("; NOT VALID: {} lightly damped pole(s) inside", b.light_poles.size()));
  }
}

struct DesignCommand {
  std::string project_path, json_path, band, fcs;
  double margin = 0.5, zeta_min = 0.02, zeta_max = 0.5;
  bool per_cell = false;

  void Add(CLI::App& app, std::function<void()>& run) {
    CLI::App* cmd = app.add_subcommand(
        "design", "choose the controller gain (and damping) for a target at a stability margin");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    cmd->add_option("--fc-hz", fcs,
                    "targeted frequency f_c (Hz), or a list a,b,c (default: analysis.targets_hz)");
    cmd->add_option("--margin", margin, "fraction of the true gain limit")->capture_default_str();
    cmd->add_option("--band", band, "band LO:HI in Hz for the objective (default 0.9–1.25 f_c)");
    cmd->add_option("--zeta-min", zeta_min, "smallest controller damping")->capture_default_str();
    cmd->add_option("--zeta-max", zeta_max, "largest controller damping")->capture_default_str();
    cmd->add_flag("--per-cell", per_cell, "tune one gain per cell (default: identical gains)");
    cmd->add_option("--json", json_path, "also write the results as JSON");
    cmd->callback([this, &run] { run = [this] { Run(); }; });
  }

  void Run() const {
    DesignContext ctx(project_path);
    const std::vector<double> targets =
        fcs.empty() ? ctx.project.analysis.targets_hz : ParseList(fcs, "--fc-hz");
    if (!(margin > 0.0 && margin < 1.0))
      throw std::invalid_argument(fmt::format("--margin must be in (0, 1); got {}.", margin));
    json designs = json::array();
    for (size_t t = 0; t < targets.size(); ++t) {
      if (t > 0) fmt::print("\n");
      designs.push_back(RunTarget(ctx, targets[t]));
    }
    if (!json_path.empty()) {
      const json doc = designs.size() == 1 ? designs[0] : json{{"designs", designs}};
      io::WriteFileAtomically(json_path, doc.dump(2) + "\n");
    }
  }

  json RunTarget(const DesignContext& ctx, double fc_hz) const {
    analysis::DesignGoal goal;
    goal.fc_hz = fc_hz;
    goal.margin = margin;
    goal.zeta_min = zeta_min;
    goal.zeta_max = zeta_max;
    goal.per_cell = per_cell;
    goal.signs = ctx.signs;
    goal.bandgap = ctx.bandgap;
    if (!band.empty()) {
      const size_t colon = band.find(':');
      if (colon == std::string::npos || band.find(':', colon + 1) != std::string::npos) {
        throw std::invalid_argument(fmt::format("--band must be LO:HI in Hz; got '{}'.", band));
      }
      goal.band_lo_hz = ParseNumber(band.substr(0, colon), "--band LO");
      goal.band_hi_hz = ParseNumber(band.substr(colon + 1), "--band HI");
    }
    if (!(fc_hz > 0.0))
      throw std::invalid_argument(fmt::format("--fc-hz must be > 0; got {}.", fc_hz));
    if (!(margin > 0.0 && margin < 1.0))
      throw std::invalid_argument(fmt::format("--margin must be in (0, 1); got {}.", margin));
    fmt::print(stderr, "designing for f_c = {:.6g} Hz ...\n", fc_hz);
    const analysis::DesignChoice d = analysis::DesignController(*ctx.evaluator, goal);
    const int n = ctx.loaded.plant.num_cells();
    fmt::print("project     {}\nplant       {}\n", project_path, ctx.loaded.description);
    fmt::print(
        "objective   mean attenuation of x{}/x{} over {:.1f}–{:.1f} Hz at {:.2f} of the "
        "true gain limit\n",
        n, ctx.project.analysis.excitation, d.band_lo_hz, d.band_hi_hz, d.margin);
    fmt::print("design      f_c = {:.6g} Hz, zeta = {:.4g}, sign", fc_hz, d.zeta);
    for (Eigen::Index i = 0; i < ctx.signs.size(); ++i) fmt::print(" {:+g}", ctx.signs[i]);
    fmt::print("\n            g =");
    for (Eigen::Index i = 0; i < d.gains.size(); ++i) fmt::print(" {:.6g}", d.gains[i]);
    fmt::print(" V/V; true limit {:.6g}× these gains\n", d.scale_limit);
    fmt::print("achieved    mean {:.2f} dB over the band ({} designs evaluated)\n", d.mean_db,
               d.evaluations);
    // How far below the quasi-static limit the true limit lies, and how much of that the
    // sensor's high-pass causes (the same beam with R_f, or R, 1e6 times larger).
    const Eigen::VectorXd qs = ctx.loaded.plant.QuasiStaticGains();
    const double qs_limit = 1.0 / std::abs(qs[0]);
    const double true_limit = d.gains[0] * d.scale_limit;
    json limits;
    limits["quasi_static_limit"] = qs_limit;
    limits["true_limit"] = true_limit;
    fmt::print(
        "limits      cell 1: true {:.6g} V/V = {:.3f} of the quasi-static 1/|G_11^qs| = "
        "{:.6g}",
        true_limit, true_limit / qs_limit, qs_limit);
    if (ctx.loaded.twin) {
      beam::BeamSpec ideal = ctx.loaded.twin->spec;
      ideal.electrical.charge_amplifier.feedback_resistance *= 1e6;
      ideal.electrical.voltage_mode.input_resistance *= 1e6;
      const beam::Twin twin = beam::BuildTwin(ideal);
      const control::GainLimit without =
          control::FindGainLimit(twin.plant, control::ControllerBank::PerCell(d.laws));
      if (without.status == control::GainLimitStatus::kFound) {
        const double g = d.gains[0] * without.scale_limit;
        fmt::print("; without the sensor high-pass {:.6g} ({:.3f})", g, g / qs_limit);
        limits["true_limit_without_high_pass"] = g;
      }
    }
    fmt::print("\n");
    PrintBandgap("strain", d.result.strain);
    PrintBandgap("rms", d.result.rms);
    if (d.result.tip) PrintBandgap("tip", *d.result.tip);
    {
      json j;
      j["stable"] = d.result.stable;
      j["fc_hz"] = fc_hz;
      j["zeta"] = d.zeta;
      j["sign"] = VectorJson(ctx.signs);
      j["gain"] = goal.per_cell ? VectorJson(d.gains) : json(d.gains[0]);
      j["gain_limit"] =
          goal.per_cell ? VectorJson(d.gains * d.scale_limit) : json(d.gains[0] * d.scale_limit);
      j["margin"] = d.margin;
      j["band_hz"] = {d.band_lo_hz, d.band_hi_hz};
      j["objective_mean_db"] = d.mean_db;
      j["cell1_limits"] = limits;
      j["strain"] = report::BandgapJson(d.result.strain);
      j["rms"] = report::BandgapJson(d.result.rms);
      if (d.result.tip) j["tip"] = report::BandgapJson(*d.result.tip);
      return j;
    }
  }
};

// A progress bar on stderr, shown once the work has taken more than a second.
class Progress {
 public:
  explicit Progress(std::string label)
      : label_(std::move(label)), start_(std::chrono::steady_clock::now()) {}
  void operator()(int done, int total) {
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (elapsed < 1.0 && done < total) return;
    if (!shown_ && done == total && elapsed < 1.0) return;
    if (done < total && elapsed - drawn_ < 0.1) return;  // redraw at most ten times a second
    drawn_ = elapsed;
    const int width = 30, filled = total > 0 ? width * done / total : width;
    fmt::print(stderr, "\r{} [{}{}] {}/{} {:.1f} s", label_, std::string(filled, '#'),
               std::string(width - filled, '.'), done, total, elapsed);
    shown_ = true;
    if (done == total) fmt::print(stderr, "\n");
  }

 private:
  std::string label_;
  std::chrono::steady_clock::time_point start_;
  double drawn_ = -1.0;
  bool shown_ = false;
};

struct SweepCommand {
  std::string project_path, out_dir, json_path, gains, zetas, fcs;
  bool curves = false;

  void Add(CLI::App& app, std::function<void()>& run) {
    CLI::App* cmd = app.add_subcommand(
        "sweep", "bandgap metrics over every combination of gain, damping and target frequency");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    cmd->add_option("--gain", gains, "gains g (V/V): A:B:N or a,b,c")->required();
    cmd->add_option("--zeta", zetas, "controller damping: A:B:N or a,b,c")->required();
    cmd->add_option("--fc-hz", fcs,
                    "target frequencies (Hz): a,b,c or A:B:N (default: analysis.targets_hz)");
    cmd->add_option("--out", out_dir, "folder for sweep.csv, sweep.json (and curves.csv)");
    cmd->add_flag("--curves", curves, "also write each point's closed-loop x_n/x_j (curves.csv)");
    cmd->add_option("--json", json_path, "also write the table as JSON to this file");
    cmd->callback([this, &run] { run = [this] { Run(); }; });
  }

  void Run() const {
    if (curves && out_dir.empty()) throw std::invalid_argument("--curves needs --out.");
    DesignContext ctx(project_path);
    analysis::SweepSpec spec;
    spec.gains = ParseValues(gains, "--gain");
    spec.zetas = ParseValues(zetas, "--zeta");
    spec.fcs_hz = fcs.empty() ? ctx.project.analysis.targets_hz : ParseValues(fcs, "--fc-hz");
    spec.signs = ctx.signs;
    spec.bandgap = ctx.bandgap;
    spec.keep_curves = curves;
    const size_t total = spec.gains.size() * spec.zetas.size() * spec.fcs_hz.size();
    Progress progress(fmt::format("sweep of {} points", total));
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<analysis::SweepPoint> points =
        analysis::RunSweep(*ctx.evaluator, spec, 0, [&](int d, int t) { progress(d, t); });
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    // The table: one row per point.
    const auto& th = ctx.bandgap.thresholds_db;
    std::string csv = "gain,zeta,fc_hz,stable,gain_limit,margin,depth_db,f_depth_hz";
    auto band_columns = [&](const std::string& prefix) {
      for (double x : th) {
        for (const char* k :
             {"f_lo_hz", "f_hi_hz", "mean_db", "rel_width", "spillover_db", "valid"})
          csv += fmt::format(",{}{}_{:g}", prefix, k, x);
      }
    };
    band_columns("");
    const bool tip = ctx.evaluator->has_tip();
    if (tip) {
      csv += ",tip_depth_db,tip_f_depth_hz";
      band_columns("tip_");
    }
    csv += "\n";
    auto band_cells = [&](const analysis::BandgapMetrics* m, size_t count) {
      std::string row;
      for (size_t b = 0; b < count; ++b) {
        if (m && m->bands[b].found) {
          const analysis::Band& x = m->bands[b];
          row += fmt::format(",{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{}", x.f_lo_hz, x.f_hi_hz,
                             x.mean_db, x.rel_width, x.spillover_db, x.valid() ? 1 : 0);
        } else {
          row += ",,,,,,0";
        }
      }
      return row;
    };
    json table = json::array();
    int stable = 0;
    for (const analysis::SweepPoint& p : points) {
      const bool ok = p.result.stable;
      stable += ok ? 1 : 0;
      csv += fmt::format("{:.10g},{:.10g},{:.10g},{},{:.10g},{:.10g}", p.gain, p.zeta, p.fc_hz,
                         ok ? 1 : 0, p.gain_limit, p.margin);
      csv +=
          ok ? fmt::format(",{:.10g},{:.10g}", p.result.strain.depth_db, p.result.strain.f_depth_hz)
             : std::string(",,");
      csv += band_cells(ok ? &p.result.strain : nullptr, th.size());
      if (tip) {
        csv += ok && p.result.tip ? fmt::format(",{:.10g},{:.10g}", p.result.tip->depth_db,
                                                p.result.tip->f_depth_hz)
                                  : std::string(",,");
        csv += band_cells(ok && p.result.tip ? &*p.result.tip : nullptr, th.size());
      }
      csv += "\n";
      json e;
      e["gain"] = p.gain;
      e["zeta"] = p.zeta;
      e["fc_hz"] = p.fc_hz;
      e["stable"] = ok;
      e["gain_limit"] = std::isfinite(p.gain_limit) ? json(p.gain_limit) : json(nullptr);
      e["margin"] = std::isfinite(p.margin) ? json(p.margin) : json(nullptr);
      if (ok) {
        e["strain"] = report::BandgapJson(p.result.strain);
        e["rms"] = report::BandgapJson(p.result.rms);
        if (p.result.tip) e["tip"] = report::BandgapJson(*p.result.tip);
      } else {
        e["unstable_poles"] = PolesJson(p.result.unstable_poles);
      }
      table.push_back(e);
    }
    json doc;
    doc["project"] = project_path;
    doc["sign"] = VectorJson(ctx.signs);
    doc["thresholds_db"] = th;
    doc["points"] = table;
    fmt::print("project     {}\nplant       {}\n", project_path, ctx.loaded.description);
    fmt::print(
        "sweep       {} gains × {} dampings × {} targets = {} points, {} stable, in {:.2f} "
        "s\n",
        spec.gains.size(), spec.zetas.size(), spec.fcs_hz.size(), points.size(), stable, seconds);
    // The best stable point per target by the 6 dB (or first) band's mean.
    size_t pick = 0;
    for (size_t b = 0; b < th.size(); ++b)
      if (th[b] == 6.0) pick = b;
    for (double fc : spec.fcs_hz) {
      const analysis::SweepPoint* best = nullptr;
      for (const analysis::SweepPoint& p : points) {
        if (p.fc_hz != fc || !p.result.stable || !p.result.strain.bands[pick].valid()) continue;
        if (!best || p.result.strain.bands[pick].mean_db < best->result.strain.bands[pick].mean_db)
          best = &p;
      }
      if (best) {
        const analysis::Band& b = best->result.strain.bands[pick];
        fmt::print(
            "f_c {:>7.6g} Hz: best {:g} dB band {:.1f}–{:.1f} Hz, mean {:.2f} dB at g = "
            "{:.6g}, zeta = {:.4g} ({:.2f} of the limit)\n",
            fc, th[pick], b.f_lo_hz, b.f_hi_hz, b.mean_db, best->gain, best->zeta, best->margin);
      } else {
        fmt::print("f_c {:>7.6g} Hz: no stable point with a valid {:g} dB band\n", fc, th[pick]);
      }
    }
    if (!out_dir.empty()) {
      const std::filesystem::path dir = CreateOutputDir(out_dir);
      if (curves) {
        std::string text = "f_hz,ol_re,ol_im";
        for (size_t k = 0; k < points.size(); ++k) text += fmt::format(",p{}_re,p{}_im", k, k);
        text += "\n";
        const Eigen::VectorXd hz = ctx.evaluator->grid().hz();
        const Eigen::VectorXcd& ol = ctx.evaluator->open_loop_ratio();
        for (Eigen::Index f = 0; f < hz.size(); ++f) {
          text += fmt::format("{:.17g},{:.17g},{:.17g}", hz[f], ol[f].real(), ol[f].imag());
          for (const analysis::SweepPoint& p : points) {
            if (p.result.stable) {
              const auto v = p.result.closed_loop_ratio[f];
              text += fmt::format(",{:.17g},{:.17g}", v.real(), v.imag());
            } else {
              text += ",,";
            }
          }
          text += "\n";
        }
        io::WriteFileAtomically((dir / "curves.csv").string(), text);
      }
      io::WriteFileAtomically((dir / "sweep.csv").string(), csv);
      io::WriteFileAtomically((dir / "sweep.json").string(), doc.dump(1) + "\n");
      fmt::print("wrote       {}/\n", out_dir);
    }
    if (!json_path.empty()) io::WriteFileAtomically(json_path, doc.dump(1) + "\n");
  }
};

struct CellsCommand {
  std::string project_path, json_path;
  double fc_hz = 0.0;

  void Add(CLI::App& app, std::function<void()>& run) {
    CLI::App* cmd = app.add_subcommand(
        "cells", "which cells matter: the attenuation lost when each controller is switched off");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    cmd->add_option("--fc-hz", fc_hz, "targeted frequency f_c (Hz)")->required();
    cmd->add_option("--json", json_path, "also write the results as JSON");
    cmd->callback([this, &run] { run = [this] { Run(); }; });
  }

  void Run() const {
    if (!(fc_hz > 0.0))
      throw std::invalid_argument(fmt::format("--fc-hz must be > 0; got {}.", fc_hz));
    DesignContext ctx(project_path);
    control::ResonantBankSpec spec = ctx.project.controller.bank;
    spec.fc_hz = fc_hz;
    const control::ControllerBank bank = control::MakeResonantBank(ctx.loaded.plant, spec);
    const auto& ac = ctx.project.analysis;
    const double lo = ac.band_lo * fc_hz, hi = ac.band_hi * fc_hz;
    const analysis::CellImportance imp =
        analysis::AnalyzeCellImportance(*ctx.evaluator, bank.laws(), lo, hi);
    const int n = ctx.loaded.plant.num_cells();
    fmt::print("project     {}\nplant       {}\n", project_path, ctx.loaded.description);
    fmt::print(
        "design      the project's controllers at f_c = {:.6g} Hz (zeta {:.3g}, g_1 = "
        "{:.6g})\n",
        fc_hz, spec.zeta, bank.laws()[0].gain);
    fmt::print("all on      mean {:.2f} dB over {:.1f}–{:.1f} Hz (strain x{}/x{})", imp.mean_db, lo,
               hi, n, ac.excitation);
    if (imp.has_tip) fmt::print(", {:.2f} dB (tip w_tip/a_base)", imp.tip_mean_db);
    fmt::print("\n\n");
    std::vector<int> near;
    if (ctx.loaded.twin) near = analysis::ModesNear(ctx.loaded.twin->frequencies_hz, fc_hz);
    fmt::print("{:>5} {:>12} {:>12} {:>14}", "cell", "lost (dB)", "mean off", "tip lost (dB)");
    for (int r : near)
      fmt::print(" {:>16}",
                 fmt::format("dθ mode {} ({:.0f} Hz)", r + 1, ctx.loaded.twin->frequencies_hz(r)));
    fmt::print("\n");
    for (const analysis::CellContribution& c : imp.cells) {
      if (c.stable) {
        fmt::print("{:>5} {:>+12.2f} {:>12.2f} {:>14}", c.cell, c.lost_db, c.mean_db,
                   imp.has_tip ? fmt::format("{:+.2f}", c.tip_lost_db) : std::string("-"));
      } else {
        fmt::print("{:>5} {:>12} {:>12} {:>14}", c.cell, "unstable", "-", "-");
      }
      for (int r : near)
        fmt::print(" {:>+16.3e}", ctx.loaded.twin->slope_difference(r, c.cell - 1));
      fmt::print("\n");
    }
    if (!json_path.empty()) {
      json j;
      j["fc_hz"] = fc_hz;
      j["zeta"] = spec.zeta;
      std::vector<double> g;
      for (const auto& law : bank.laws()) g.push_back(law.gain);
      j["gain"] = g;
      j["sign"] = VectorJson(ctx.signs);
      j["band_hz"] = {lo, hi};
      j["mean_db"] = imp.mean_db;
      if (imp.has_tip) j["tip_mean_db"] = imp.tip_mean_db;
      j["cells"] = json::array();
      for (const analysis::CellContribution& c : imp.cells) {
        json e{{"cell", c.cell}, {"stable", c.stable}};
        e["mean_db_off"] = c.stable ? json(c.mean_db) : json(nullptr);
        e["lost_db"] = c.stable ? json(c.lost_db) : json(nullptr);
        if (imp.has_tip) e["tip_lost_db"] = c.stable ? json(c.tip_lost_db) : json(nullptr);
        j["cells"].push_back(e);
      }
      if (!near.empty()) {
        j["modes_near"] = json::array();
        for (int r : near) {
          std::vector<double> slope;
          for (int i = 0; i < n; ++i) slope.push_back(ctx.loaded.twin->slope_difference(r, i));
          j["modes_near"].push_back({{"mode", r + 1},
                                     {"frequency_hz", ctx.loaded.twin->frequencies_hz(r)},
                                     {"slope_difference", slope}});
        }
      }
      io::WriteFileAtomically(json_path, j.dump(2) + "\n");
    }
  }
};

// ---- the sampled-data experiment ------------------------------------------------------------

std::string FormatFixed(const digital::FixedFormat& f) {
  return fmt::format("{} bits, {} fraction", f.word, f.fraction);
}

// One line per part of the digital implementation, for `simulate` and `export`.
void PrintDigital(const digital::DigitalSpec& d) {
  fmt::print("digital     {:.6g} Hz, delay {} sample{}, {} biquads", d.fs_hz, d.delay_samples,
             d.delay_samples == 1 ? "" : "s", digital::ToString(d.method));
  if (d.fixed_point) {
    fmt::print(" in fixed point (coefficients {}, signals {}, rounding {})",
               FormatFixed(d.fixed.coefficients), FormatFixed(d.fixed.signals),
               digital::ToString(d.fixed.rounding));
  } else {
    fmt::print(" in double precision");
  }
  fmt::print("\n");
  if (d.quantize) {
    fmt::print("converters  ADC {:g}…{:g} V {} bit, DAC {:g}…{:g} V {} bit\n", d.adc.min_v,
               d.adc.max_v, d.adc.bits, d.dac.min_v, d.dac.max_v, d.dac.bits);
  } else {
    fmt::print("converters  ideal (no quantization or saturation)\n");
  }
  if (d.amplifier) {
    fmt::print(
        "amplifier   {:g} V/V, {:g}…{:g} V around {:g} V (command swing {:+.3g}…{:+.3g} V)\n",
        d.amplifier->gain, d.amplifier->min_v, d.amplifier->max_v, d.amplifier->bias_v,
        (d.amplifier->min_v - d.amplifier->bias_v) / d.amplifier->gain,
        (d.amplifier->max_v - d.amplifier->bias_v) / d.amplifier->gain);
  } else {
    fmt::print("amplifier   no output limits\n");
  }
}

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

// Every recorded sample: t, the injected signal, the sensors, the commands.
std::string TimeSeriesCsv(const digital::SimulationRecord& rec) {
  const int n = static_cast<int>(rec.sensors.size());
  std::string out = "t_s,d_v";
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
  j["saturation"] = {
      {"adc", s.adc}, {"controller", s.controller}, {"dac", s.dac}, {"amplifier", s.amplifier}};
  j["real_time_factor"] = r.record.real_time_factor;
  j["samples"] = r.record.injected.size();
  j["fs_hz"] = spec.digital.fs_hz;
  j["delay_samples"] = spec.digital.delay_samples;
  j["stable"] = r.stable();
  j["spectral_radius"] = r.stability.spectral_radius;
  j["excitation"] = {
      {"kind", digital::ToString(spec.excitation.kind)},
      {"cell", spec.excitation_cell + 1},
      {"amplitude_v", spec.excitation.amplitude_v},
      {"f_lo_hz", spec.excitation.f_lo_hz},
      {"f_hi_hz", spec.excitation.f_hi_hz},
      {"duration_s", static_cast<double>(r.record.injected.size()) / spec.digital.fs_hz}};
  j["digital_depth_db"] = r.cost.digital_bandgap.depth_db;
  j["continuous_depth_db"] = r.cost.continuous_bandgap.depth_db;
  j["digital_gain_scale_limit"] = r.cost.digital_gain_scale_limit;
  j["continuous_gain_scale_limit"] = r.cost.continuous_gain_scale_limit;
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
  return j;
}

// The project as the sampled-data experiment needs it: a beam model keeps its modes up to
// modes.cutoff_factor × f_s (sysid::ExperimentBeamSpec).
io::Project ExperimentProject(io::Project project) {
  if (project.beam)
    project.beam = sysid::ExperimentBeamSpec(*project.beam, project.experiment.digital.fs_hz);
  return project;
}

struct SimulateCommand {
  std::string project_path, out_dir, json_path, excitation;
  // NaN: not given (the project's [excitation] value stands).
  double duration_s = std::numeric_limits<double>::quiet_NaN();
  double amplitude_v = std::numeric_limits<double>::quiet_NaN();
  bool time_series = false;

  void Add(CLI::App& app, std::function<void()>& run) {
    CLI::App* cmd = app.add_subcommand(
        "simulate",
        "the experiment on the twin: the controllers at the sample rate, a signal at one "
        "actuator, the estimated transmissibility against the prediction");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    cmd->add_option("--duration", duration_s, "record length, s (default: [excitation])");
    cmd->add_option("--excitation", excitation,
                    "log_chirp (chirp), linear_chirp, multisine or noise (default: [excitation])");
    cmd->add_option("--amplitude", amplitude_v, "excitation amplitude, V (default: [excitation])");
    cmd->add_option("--out", out_dir,
                    "folder for estimated.csv, predicted.csv and the time series");
    cmd->add_flag("--time-series", time_series, "also write time_series.csv (needs --out)");
    cmd->add_option("--json", json_path, "also write the comparison as JSON");
    cmd->callback([this, &run] { run = [this] { Run(); }; });
  }

  void Run() const {
    if (time_series && out_dir.empty())
      throw std::invalid_argument("--time-series needs --out DIR.");
    const io::Project project = ExperimentProject(io::ReadProject(project_path));
    sysid::ExperimentSpec spec = project.experiment;
    if (!std::isnan(duration_s)) {
      if (!(duration_s > 0.0) || !std::isfinite(duration_s))
        throw std::invalid_argument(fmt::format("--duration must be > 0 s; got {}.", duration_s));
      spec.excitation.duration_s = duration_s;
    }
    if (!excitation.empty()) spec.excitation.kind = digital::ExcitationKindFromString(excitation);
    if (!std::isnan(amplitude_v)) {
      if (!(amplitude_v > 0.0) || !std::isfinite(amplitude_v))
        throw std::invalid_argument(fmt::format("--amplitude must be > 0 V; got {}.", amplitude_v));
      spec.excitation.amplitude_v = amplitude_v;
    }
    spec.record_commands = time_series;
    spec.Validate();
    const ProjectPlant loaded = LoadPlant(project);
    const control::ControllerBank bank =
        control::MakeResonantBank(loaded.plant, project.controller.bank);
    if (spec.excitation_cell >= loaded.plant.num_cells()) {
      throw std::invalid_argument(fmt::format("{}: excitation.cell must be a cell in 1…{}; got {}.",
                                              project_path, loaded.plant.num_cells(),
                                              spec.excitation_cell + 1));
    }
    const auto& e = spec.excitation;
    fmt::print("project     {}\nplant       {}\n", project_path, loaded.description);
    if (project.beam && !project.beam->modes.count) {
      fmt::print(
          "modes       up to {:g} × f_s = {:.4g} kHz: under the hold, modes near and above "
          "f_s alias into the band\n",
          project.beam->modes.cutoff_factor,
          project.beam->modes.cutoff_factor * project.beam->modes.frequency_of_interest_hz / 1e3);
    }
    fmt::print("controllers resonant low-pass at f_c = {:.6g} Hz, zeta {:.3g}, g_1 = {:.6g}\n",
               bank[0].omega_c / (2 * std::numbers::pi), bank[0].zeta, bank[0].gain);
    PrintDigital(spec.digital);
    fmt::print("excitation  {} at actuator {}, {:g} V, {:g}–{:g} Hz, {:g} s\n",
               digital::ToString(e.kind), spec.excitation_cell + 1, e.amplitude_v, e.f_lo_hz,
               e.f_hi_hz, e.duration_s);
    fmt::print(stderr, "simulating {:g} s of the loop at {:g} Hz …\n", e.duration_s,
               spec.digital.fs_hz);
    const auto start = std::chrono::steady_clock::now();
    const sysid::ExperimentResult r = sysid::RunExperiment(loaded.plant, bank, spec);
    if (!r.stable()) {
      throw std::invalid_argument(fmt::format(
          "{}: the digital loop is unstable (spectral radius {:.6g}); at a delay of {} sample{} "
          "it is stable only below {:.4g}× the design gains. Lower controller.gain_fraction or "
          "digital.delay_samples.",
          project_path, r.stability.spectral_radius, spec.digital.delay_samples,
          spec.digital.delay_samples == 1 ? "" : "s", r.stability.gain_scale_limit));
    }
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const int n = loaded.plant.num_cells();
    const int last = spec.excitation_cell == n - 1 ? 1 : n;
    const auto& c = r.end_to_end;
    fmt::print(
        "\nsimulation  {} samples in {:.3f} s of loop time ({:.0f}x real time); {:.3f} s "
        "with estimation and prediction\n",
        r.record.injected.size(), r.record.wall_seconds, r.record.real_time_factor, wall);
    const auto& s = r.record.saturation;
    fmt::print("saturation  {} (ADC {}, controller {}, DAC {}, amplifier {})\n", s.total(), s.adc,
               s.controller, s.dac, s.amplifier);
    if (s.total() > 0) {
      fmt::print(stderr,
                 "warning: {} samples clipped; the loop is not linear there and the estimate "
                 "departs from the prediction (lower --amplitude)\n",
                 s.total());
    }
    if (!r.quantization.empty()) {
      double coeff = 0.0, pole = 0.0;
      for (const auto& q : r.quantization) {
        coeff = std::max(coeff, q.max_coefficient_error);
        pole = std::max(pole, q.pole_displacement);
      }
      fmt::print("quantization max coefficient error {:.3g}, max pole displacement {:.3g}\n", coeff,
                 pole);
    }
    fmt::print("estimate    Welch H1, {} segments of {} samples, {} window\n", r.estimate.segments,
               spec.welch.segment_length, sysid::ToString(spec.welch.window));
    fmt::print(
        "x{}/x{}       estimated vs digital prediction: RMS {:.3f} dB, max {:.3f} dB over {} of "
        "{} bins ({:.0f} %) with coherence > {:g}\n",
        last, spec.excitation_cell + 1, c.rms_db_error, c.max_db_error, c.coherent_bins,
        c.band_bins, 100 * c.coherent_fraction(), spec.coherence_threshold);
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
    fmt::print("gain limit  {:.4g}x the design gains (digital) vs {:.4g}x (continuous)\n",
               r.cost.digital_gain_scale_limit, r.cost.continuous_gain_scale_limit);
    if (!out_dir.empty()) {
      const std::filesystem::path dir = CreateOutputDir(out_dir);
      io::WriteFileAtomically((dir / "estimated.csv").string(), ExperimentCsv(r, false));
      io::WriteFileAtomically((dir / "predicted.csv").string(), ExperimentCsv(r, true));
      if (time_series)
        io::WriteFileAtomically((dir / "time_series.csv").string(), TimeSeriesCsv(r.record));
      fmt::print("wrote       {}\n", dir.string());
    }
    if (!json_path.empty())
      io::WriteFileAtomically(json_path, ExperimentJson(r, spec).dump(2) + "\n");
  }
};

struct ExportCommand {
  std::string project_path, format = "json", out_path;

  void Add(CLI::App& app, std::function<void()>& run) {
    CLI::App* cmd = app.add_subcommand(
        "export", "the controller bank for the target: biquad coefficients as JSON or a C header");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    cmd->add_option("--format", format, "json or c-header")->capture_default_str();
    cmd->add_option("--out", out_path, "output file")->required();
    cmd->callback([this, &run] { run = [this] { Run(); }; });
  }

  void Run() const {
    if (format != "json" && format != "c-header") {
      throw std::invalid_argument(
          fmt::format("--format must be json or c-header; got '{}'.", format));
    }
    const io::Project project = io::ReadProject(project_path);
    const ProjectPlant loaded = LoadPlant(project);
    const control::ControllerBank bank =
        control::MakeResonantBank(loaded.plant, project.controller.bank);
    const digital::DigitalSpec& d = project.experiment.digital;
    const digital::ControllerExport e = digital::MakeControllerExport(
        bank.laws(), d.fs_hz, d.method, d.delay_samples, d.fixed, project_path);
    io::WriteFileAtomically(out_path, format == "json" ? digital::ControllerExportJson(e)
                                                       : digital::ControllerExportCHeader(e));
    fmt::print("project     {}\nplant       {}\n", project_path, loaded.description);
    PrintDigital(d);
    fmt::print("wrote       {} ({} biquads, {})\n", out_path, e.cells.size(), format);
  }
};

// ---- identification and FRF files -----------------------------------------------------------

json IdentifyJson(const sysid::VectorFitReport& r) {
  json j;
  j["order"] = r.order;
  j["iterations"] = r.iterations;
  j["converged"] = r.converged();
  j["status"] = sysid::ToString(r.status);
  j["flipped_poles"] = r.flipped_poles;
  j["worst_rms_rel_error"] = r.worst_rms_rel_error;
  j["poles"] = json::array();
  for (Eigen::Index k = 0; k < r.poles.size(); ++k)
    j["poles"].push_back({r.poles(k).real(), r.poles(k).imag()});
  j["pole_frequency_hz"] = VectorJson(r.pole_frequency_hz);
  j["pole_damping"] = VectorJson(r.pole_damping);
  j["rms_rel_error"] = MatrixRowsJson(r.rms_rel_error);
  j["tried_orders"] = r.tried_orders;
  j["tried_errors"] = r.tried_errors;
  j["realized_states"] = r.realized_states;
  j["rank_tolerance"] = r.rank_tolerance;
  j["realized_worst_rms_rel_error"] = r.realized_worst_rms_rel_error;
  j["message"] = r.message;
  return j;
}

// "a,b,c" as a list of names (empty text: no list).
std::vector<std::string> ParseNames(const std::string& text) {
  std::vector<std::string> names;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');) {
    if (!item.empty()) names.push_back(item);
  }
  return names;
}

struct IdentifyCommand {
  std::string measured, out_path, json_path, order = "auto", weight = "uniform", outputs, inputs;
  bool symmetric = false, no_d = false, with_e = false, reduce = false;
  int max_order = 80;

  void Add(CLI::App& app, std::function<void()>& run) {
    CLI::App* cmd = app.add_subcommand(
        "identify", "fit a plant to measured FRFs (UFF58, MAT or CSV) by vector fitting");
    cmd->add_option("measured", measured, "measured FRF file: .uff/.unv, .mat or .csv")->required();
    cmd->add_option("--order", order, "number of poles, or auto")->capture_default_str();
    cmd->add_option("--max-order", max_order, "largest order tried by --order auto")
        ->capture_default_str();
    cmd->add_option("--weight", weight, "uniform or inverse_magnitude")->capture_default_str();
    cmd->add_option("--outputs", outputs,
                    "the sensors to fit, e.g. Vs1,Vs2,... (default: every output)");
    cmd->add_option("--inputs", inputs,
                    "the actuators to fit, in the sensors' order (default: every input)");
    cmd->add_flag("--symmetric", symmetric, "reciprocal plant: symmetric residues");
    cmd->add_flag("--no-d", no_d, "no constant term D");
    cmd->add_flag("--e", with_e, "fit a proportional term s E (judged, not kept in the plant)");
    cmd->add_flag("--reduce", reduce,
                  "a lower-order plant: drop the residues' singular components that move no "
                  "entry by more than 5 % of the fit error (faster analyses; see "
                  "docs/frf-files.md)");
    cmd->add_option("--out", out_path, "the identified plant (JSON)")->required();
    cmd->add_option("--json", json_path, "also write the fit report as JSON");
    cmd->callback([this, &run] { run = [this] { Run(); }; });
  }

  void Run() const {
    sysid::VectorFitOptions o;
    if (order == "auto") {
      o.order = 0;
    } else {
      const double v = ParseNumber(order, "--order");
      if (v != std::floor(v) || v < 1 || v > 10000)
        throw std::invalid_argument(
            fmt::format("--order must be a positive integer or auto; got '{}'.", order));
      o.order = static_cast<int>(v);
    }
    o.max_order = max_order;
    o.weight = sysid::FitWeightFromString(weight);
    if (o.weight == sysid::FitWeight::kUser)
      throw std::invalid_argument("--weight user needs weights; use uniform or inverse_magnitude.");
    o.symmetric = symmetric;
    o.fit_d = !no_d;
    o.fit_e = with_e;
    if (reduce) o.realization_growth = 0.05;
    std::vector<std::string> notes;
    const io::FrfMatrix m = io::SelectChannels(io::ReadFrfFile(measured, &notes),
                                               ParseNames(outputs), ParseNames(inputs));
    for (const auto& note : notes) fmt::print(stderr, "note: {}\n", note);
    o.Validate(m.response.num_frequencies(), m.response.num_outputs(), m.response.num_inputs());
    const Eigen::VectorXd f = m.response.grid().hz();
    fmt::print("measured    {}: {} {}×{}, {} points, {:.6g}–{:.6g} Hz\n", measured,
               io::ToString(m.function), m.outputs.size(), m.inputs.size(), f.size(), f(0),
               f(f.size() - 1));
    fmt::print(
        stderr, "fitting {} …\n",
        o.order > 0 ? fmt::format("{} poles", o.order) : std::string("with the order found"));
    const auto start = std::chrono::steady_clock::now();
    const sysid::VectorFitResult r = sysid::VectorFit(m, o);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const sysid::VectorFitReport& rep = r.report;
    fmt::print("fit         {} poles, {} iterations, {} in {:.2f} s\n", rep.order, rep.iterations,
               sysid::ToString(rep.status), wall);
    fmt::print(
        "error       worst relative RMS error per entry {:.3g} ({} unstable poles flipped)\n",
        rep.worst_rms_rel_error, rep.flipped_poles);
    fmt::print("poles in the band:\n{:>6} {:>14} {:>10}\n", "pole", "f (Hz)", "zeta");
    int shown = 0;
    for (Eigen::Index k = 0; k < rep.poles.size(); ++k) {
      if (rep.poles(k).imag() < 0.0) continue;
      const double fk = rep.pole_frequency_hz(k);
      if (fk < f(0) || fk > f(f.size() - 1)) continue;
      fmt::print("{:>6} {:>14.6g} {:>10.4g}\n", ++shown, fk, rep.pole_damping(k));
    }
    if (!rep.message.empty()) fmt::print("note        {}\n", rep.message);
    // A charge-amplified measurement has G(0) = 0: declare the plateau as G^qs, which the sign
    // rule and the gain fraction need. The plateau lies below the first lightly damped pole.
    lti::Plant plant = r.plant;
    if (m.outputs.size() == m.inputs.size()) {
      double first = f(f.size() - 1);
      for (Eigen::Index k = 0; k < rep.poles.size(); ++k) {
        if (rep.poles(k).imag() > 0.0 && rep.pole_damping(k) < 0.2 &&
            rep.pole_frequency_hz(k) > f(0))
          first = std::min(first, rep.pole_frequency_hz(k));
      }
      if (0.5 * first > f(0)) {
        const sysid::QuasiStaticEstimate q =
            sysid::EstimateQuasiStaticGain(plant, f(0), 0.5 * first);
        if (q.needed) plant = plant.WithQuasiStaticGain(q.gain);
        fmt::print("quasi-static {}\n", q.message);
      }
    }
    if (rep.rank_tolerance > 0.0) {
      fmt::print(
          "realization {} states: residue components below {:.0e} of each pole's largest "
          "dropped (worst entry error {:.3g})\n",
          rep.realized_states, rep.rank_tolerance, rep.realized_worst_rms_rel_error);
    }
    io::WritePlantJson(plant, out_path);
    fmt::print("wrote       {} ({} states)\n", out_path, plant.state_space().num_states());
    if (!json_path.empty()) io::WriteFileAtomically(json_path, IdentifyJson(rep).dump(2) + "\n");
  }
};

struct ConvertCommand {
  std::string in_path, out_path;
  bool info = false;

  void Add(CLI::App& app, std::function<void()>& run) {
    CLI::App* cmd = app.add_subcommand(
        "convert", "convert measured FRFs between UFF58, MAT and CSV (by extension), or --info");
    cmd->add_option("in", in_path, "input file: .uff/.unv, .mat or .csv")->required();
    cmd->add_option("out", out_path, "output file: .uff, .mat or .csv");
    cmd->add_flag("--info", info, "print what the input holds instead");
    cmd->callback([this, &run] { run = [this] { Run(); }; });
  }

  void Run() const {
    if (info) {
      if (!out_path.empty()) throw std::invalid_argument("--info takes no output file.");
      fmt::print("{}", io::DescribeFrfFile(in_path));
      return;
    }
    if (out_path.empty()) throw std::invalid_argument("convert needs an output file (or --info).");
    io::FrfFormatOf(out_path);  // reject an unknown extension before reading
    std::vector<std::string> notes;
    const io::FrfMatrix m = io::ReadFrfFile(in_path, &notes);
    for (const auto& note : notes) fmt::print(stderr, "note: {}\n", note);
    io::WriteFrfFile(m, out_path);
    fmt::print("wrote       {} ({}, {} {}×{}, {} points)\n", out_path,
               io::ToString(io::FrfFormatOf(out_path)), io::ToString(m.function), m.outputs.size(),
               m.inputs.size(), m.response.num_frequencies());
  }
};

}  // namespace

void AddCommands(CLI::App& app, std::function<void()>& run) {
  // The command objects live as long as the program: their options are bound to their members.
  static RunCommand run_command;
  static TransmissibilityCommand transmissibility_command;
  static StabilityCommand stability_command;
  static ModesCommand modes_command;
  static ModelCommand model_command;
  static DesignCommand design_command;
  static SweepCommand sweep_command;
  static CellsCommand cells_command;
  static SimulateCommand simulate_command;
  static ExportCommand export_command;
  static IdentifyCommand identify_command;
  static ConvertCommand convert_command;
  run_command.Add(app, run);
  design_command.Add(app, run);
  sweep_command.Add(app, run);
  cells_command.Add(app, run);
  simulate_command.Add(app, run);
  export_command.Add(app, run);
  identify_command.Add(app, run);
  convert_command.Add(app, run);
  modes_command.Add(app, run);
  model_command.Add(app, run);
  transmissibility_command.Add(app, run);
  stability_command.Add(app, run);
}

}  // namespace metabeam::cli
