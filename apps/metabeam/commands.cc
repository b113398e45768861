#include "commands.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/analysis/design_analysis.h"
#include "metabeam/beam/twin.h"
#include "metabeam/control/controller_bank.h"
#include "metabeam/control/resonant_bank.h"
#include "metabeam/control/stability.h"
#include "metabeam/io/atomic_file.h"
#include "metabeam/io/frf_csv.h"
#include "metabeam/io/plant_json.h"
#include "metabeam/io/project.h"
#include "metabeam/io/transmissibility_csv.h"
#include "metabeam/lti/frequency_grid.h"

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

// ---- plants from projects -------------------------------------------------------------------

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

beam::Twin LoadTwin(const io::Project& project, const char* command) {
  if (!project.beam) {
    throw std::invalid_argument(fmt::format(
        "{}: `metabeam {}` needs a beam model ([beam] and its tables); this project names the "
        "plant file '{}'.",
        project.path, command, project.plant_file));
  }
  return BuildProjectTwin(project);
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

  void Add(CLI::App& app, std::function<void()>& run) {
    CLI::App* cmd = app.add_subcommand("run", "the main job: analyse a project file end to end");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    cmd->add_option("--out", out_dir,
                    "folder for the result files (transmissibility.csv, summary.json)");
    cmd->add_option("--json", json_path, "also write the summary as JSON to this file");
    cmd->callback([this, &run] { run = [this] { Run(); }; });
  }

  void Run() const {
    const io::Project project = io::ReadProject(project_path);
    const ProjectPlant loaded = LoadPlant(project);
    const lti::Plant& plant = loaded.plant;
    const int n = plant.num_cells();
    const control::ResonantBankSpec& spec = project.controller.bank;
    const auto& ac = project.analysis;
    if (ac.excitation > n) {
      throw std::invalid_argument(
          fmt::format("{}: analysis.excitation must be a cell in 1…{}; got {}.", project_path, n,
                      ac.excitation));
    }
    const control::ControllerBank bank = control::MakeResonantBank(plant, spec);
    analysis::DesignAnalysisOptions options;
    options.grid = ac.log_spacing
                       ? lti::FrequencyGrid::LogarithmicHz(ac.f_start_hz, ac.f_stop_hz, ac.points)
                       : lti::FrequencyGrid::LinearHz(ac.f_start_hz, ac.f_stop_hz, ac.points);
    options.excitation = ac.excitation - 1;
    options.fc_hz = spec.fc_hz;
    options.window_lo = ac.window_lo;
    options.window_hi = ac.window_hi;
    options.band_lo = ac.band_lo;
    options.band_hi = ac.band_hi;

    std::vector<double> gains;
    for (const auto& law : bank.laws()) gains.push_back(law.gain);
    const auto [g_min, g_max] = std::minmax_element(gains.begin(), gains.end());
    fmt::print("project     {}\n", project_path);
    if (loaded.twin) {
      fmt::print("plant       {}; {} states with the electrical chain\n", loaded.description,
                 plant.state_space().num_states());
    } else {
      fmt::print("plant       {}: {} cells, {} states\n", loaded.description, n,
                 plant.state_space().num_states());
    }
    fmt::print("controller  resonant low-pass, f_c = {:.6g} Hz, zeta = {:.3g}, ", spec.fc_hz,
               spec.zeta);
    if (spec.gain) {
      fmt::print("g = {:.6g}", *spec.gain);
    } else {
      fmt::print("g_i = {:.3g}/|G_ii^qs| ({:.6g}…{:.6g})", spec.gain_fraction, *g_min, *g_max);
    }
    fmt::print(", sign {}\n",
               spec.sign ? fmt::format("{:+g}", *spec.sign) : std::string("auto (-sign G_ii^qs)"));

    const analysis::DesignAnalysis result = analysis::AnalyzeDesign(plant, bank, options);
    fmt::print("verdict     {}\n", result.stability.message);
    fmt::print("            {}\n", GainLimitLine(result.limit));

    json summary;
    summary["project"] = project_path;
    summary["plant"] = loaded.twin ? json("beam model") : json(project.plant_file);
    if (loaded.twin) summary["frequencies_hz"] = VectorJson(loaded.twin->frequencies_hz);
    summary["fc_hz"] = spec.fc_hz;
    summary["zeta"] = spec.zeta;
    summary["gain"] = gains;
    summary["stable"] = result.stability.stable;
    summary["gain_limit_status"] = control::ToString(result.limit.status);
    summary["gain_scale_limit"] = GainScaleJson(result.limit);
    summary["qs_gain"] = VectorJson(result.limit.qs_gain);
    summary["poles"] = PolesJson(result.stability.poles);
    std::string csv;
    if (result.has_response) {
      const auto& s = result.summary;
      fmt::print(
          "x{}/x{}       depth {:.2f} dB at {:.1f} Hz (window {:.0f}–{:.0f} Hz); mean {:.2f} dB "
          "over {:.0f}–{:.0f} Hz\n",
          n, ac.excitation, s.depth_db, s.f_depth_hz, ac.window_lo * spec.fc_hz,
          ac.window_hi * spec.fc_hz, s.mean_db, s.band_lo_hz, s.band_hi_hz);
      summary["depth_db"] = s.depth_db;
      summary["f_depth_hz"] = s.f_depth_hz;
      summary["mean_db"] = s.mean_db;
      summary["band_hz"] = {s.band_lo_hz, s.band_hi_hz};
      csv = io::FormatTransmissibilityCsv(result.open_loop, result.closed_loop, n - 1);
    } else {
      fmt::print("x{}/x{}       no bandgap: the loop is unstable\n", n, ac.excitation);
    }
    const std::string text = summary.dump(2) + "\n";
    if (!out_dir.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(out_dir, ec);
      if (ec) {
        throw std::invalid_argument(fmt::format("cannot create '{}': {}.", out_dir, ec.message()));
      }
      const std::filesystem::path dir(out_dir);
      if (!csv.empty()) io::WriteFileAtomically((dir / "transmissibility.csv").string(), csv);
      io::WriteFileAtomically((dir / "summary.json").string(), text);
      fmt::print("wrote       {}/\n", out_dir);
    }
    if (!json_path.empty()) io::WriteFileAtomically(json_path, text);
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
        "of a project's beam model");
    cmd->add_option("project", project_path, "project file (TOML) with a [beam] model")->required();
    cmd->add_option("--json", json_path, "also write the results as JSON");
    cmd->callback([this, &run] { run = [this] { Run(); }; });
  }

  void Run() const {
    const io::Project project = io::ReadProject(project_path);
    const beam::Twin twin = LoadTwin(project, "modes");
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
    fmt::print("\nquasi-static loop gain G^qs (V/V; row = sensor i, column = actuator j):\n");
    fmt::print("{:>7}", "");
    for (int j = 1; j <= n; ++j) fmt::print(" {:>10}", fmt::format("Va{}", j));
    fmt::print("\n");
    for (int i = 0; i < n; ++i) {
      fmt::print("{:>7}", fmt::format("Vs{}", i + 1));
      for (int j = 0; j < n; ++j) fmt::print(" {:>+10.3e}", twin.quasi_static_gain(i, j));
      fmt::print("\n");
    }
    const Eigen::VectorXd diag = twin.quasi_static_gain.diagonal();
    double cross = 0.0;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        if (i != j) cross = std::max(cross, std::abs(twin.quasi_static_gain(i, j)));
    fmt::print(
        "collocated G_ii^qs {:.6g}…{:.6g} V/V; largest cross-gain |G_ij^qs| {:.3g} "
        "({:.2g} of the collocated)\n",
        diag.minCoeff(), diag.maxCoeff(), cross, cross / diag.cwiseAbs().maxCoeff());
    if (!json_path.empty()) io::WriteFileAtomically(json_path, ModesJson(twin).dump(2) + "\n");
  }
};

struct ModelCommand {
  std::string project_path, out, f_hz, json_path;
  bool log = false;

  void Add(CLI::App& app, std::function<void()>& run) {
    CLI::App* cmd = app.add_subcommand(
        "model",
        "build a project's beam model and write it as a plant file, or its frequency "
        "response as CSV");
    cmd->add_option("project", project_path, "project file (TOML) with a [beam] model")->required();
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
    const beam::Twin twin = LoadTwin(project, "model");
    if (f_hz.empty() && log) throw std::invalid_argument("--log needs --f-hz.");
    fmt::print("project     {}\n", project_path);
    PrintModelLine(twin);
    const lti::StateSpace& ss = twin.plant.state_space();
    if (f_hz.empty()) {
      io::WritePlantJson(twin.plant, out);
      fmt::print("wrote       {}: {} states, {} inputs, {} outputs, with G^qs\n", out,
                 ss.num_states(), ss.num_inputs(), ss.num_outputs());
    } else {
      const lti::FrequencyGrid grid = ParseGridHz(f_hz, log);
      io::WriteFileAtomically(out, io::FormatFrfCsv(twin.plant.FullResponse(grid)));
      fmt::print("wrote       {}: {} × {} channels at {} frequencies ({:.6g}–{:.6g} Hz)\n", out,
                 ss.num_outputs(), ss.num_inputs(), grid.size(), grid[0] / lti::kTwoPi,
                 grid[grid.size() - 1] / lti::kTwoPi);
    }
    if (!json_path.empty()) io::WriteFileAtomically(json_path, ModesJson(twin).dump(2) + "\n");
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
  run_command.Add(app, run);
  modes_command.Add(app, run);
  model_command.Add(app, run);
  transmissibility_command.Add(app, run);
  stability_command.Add(app, run);
}

}  // namespace metabeam::cli
