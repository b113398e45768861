#include "metabeam/study/budget.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include "metabeam/analysis/sweep.h"
#include "metabeam/beam/electrical.h"
#include "metabeam/beam/fe_model.h"
#include "metabeam/beam/mesh.h"
#include "metabeam/beam/twin.h"
#include "metabeam/control/stability.h"
#include "metabeam/digital/sampled_loop.h"
#include "metabeam/io/plant_json.h"
#include "metabeam/study/identify.h"
#include "metabeam/study/loop.h"
#include "metabeam/sysid/experiment.h"

namespace metabeam::study {
namespace {

constexpr double kComplexBytes = 16.0;
constexpr double kDoubleBytes = 8.0;
// A dense real nonsymmetric eigenvalue problem without vectors (Hessenberg reduction and the
// shifted QR iteration) takes about 10 S³ floating-point operations (Golub and Van Loan,
// Matrix Computations, 4th ed., §7.5.6); one core sustains about 1e9 of them per second on
// these unblocked kernels.
constexpr double kEigenFlopsPerCube = 10.0;
constexpr double kFlopsPerSecond = 1e9;
// The text of one number in the CSV files (a field like "-1.234567890e-05,").
constexpr double kCsvBytesPerNumber = 18.0;

// The eigenvalue problems of a gain-limit search with the default options: doubling up to
// max_scale, the scan, and bisection to the relative tolerance, plus the verdict at scale 1.
double GainLimitEigenSolves() {
  const control::GainLimitOptions o;
  return 2.0 + std::ceil(std::log2(o.max_scale)) + o.scan_points +
         std::ceil(std::log2(1.0 / o.relative_tolerance));
}

std::string Count(double x) { return fmt::format("{:.10g}", x); }

// The analysis grid's frequencies, as a driver: analysis.points, or a measured plant's grid.
std::string PointsDriver(const io::Project& project, const ModelSize& size) {
  if (size.grid_points > 0) return size.driver;
  return ProjectDriver(project, "analysis.points", fmt::format("{}", project.analysis.points));
}

// A measured plant is analysed on its own grid: the estimates count its frequencies.
io::Project OnPlantGrid(const io::Project& project, const ModelSize& size) {
  if (size.grid_points <= 0) return project;
  io::Project p = project;
  p.analysis.points = size.grid_points;
  return p;
}

// The loop response on F frequencies and what DesignEvaluator keeps of it: G (n × n) and the
// engine's copies of it (complex, split, and its eigen-route weights, plus those of the two
// gain directions its common-law route keeps, 2 (n² + n)), and the open-loop and tip paths
// (about 6 n + 4 columns).
ResourceTerm LoopResponseTerm(const ModelSize& size, double F, const std::string& driver) {
  const double n = size.cells;
  const double columns = 7.0 * n * n + 5.0 * n + 4.0 + 6.0 * n;
  ResourceTerm t;
  t.bytes = F * kComplexBytes * columns;
  // Each frequency: a modal evaluation of p × m channels over S states.
  t.seconds = F * size.states * std::max(1, size.outputs) * std::max(1, size.inputs) * 8.0 /
              kFlopsPerSecond;
  t.driver = driver;
  t.what = fmt::format(
      "G and the closed-loop engine's copies at every frequency: {} × (7 × {}² + 11 × {} + 4) × "
      "16 B",
      Count(F), size.cells, size.cells);
  return t;
}

// Closed-loop poles: the closed-loop A of S + 2n states, dense, with its balanced and
// Hessenberg copies and the eigensolver's work; `solves` eigenvalue problems in a row.
ResourceTerm LoopTerm(const ModelSize& size, double solves, const std::string& purpose) {
  const double s = size.states + 2.0 * size.cells;
  ResourceTerm t;
  t.bytes = 4.0 * s * s * kDoubleBytes;
  t.seconds = solves * kEigenFlopsPerCube * s * s * s / kFlopsPerSecond;
  t.driver = size.driver;
  t.what =
      fmt::format("{}: {} eigenvalue problems of the closed loop's {} states, 4 × {}² × 8 B each",
                  purpose, Count(solves), Count(s), Count(s));
  return t;
}

// A table of `rows` results of `bytes_each`, named by `driver`.
ResourceTerm TableTerm(double rows, double bytes_each, const std::string& driver,
                       const std::string& what) {
  ResourceTerm t;
  t.bytes = rows * bytes_each;
  t.driver = driver;
  t.what = fmt::format("{}: {} × {} B", what, Count(rows), Count(std::round(bytes_each)));
  return t;
}

// One design result (DesignChoice and its metrics), for the per-target terms: the struct and
// its bands for each metric and threshold.
double DesignResultBytes(const io::Project& project) {
  const double bands = static_cast<double>(project.analysis.thresholds_db.size());
  constexpr double kLawsAndVectors = 512.0;  // the laws, gains and small vectors of a result
  return sizeof(analysis::SweepPoint) + 3.0 * bands * sizeof(analysis::Band) + kLawsAndVectors;
}

}  // namespace

double ResourceEstimate::bytes() const {
  double sum = 0.0;
  for (const ResourceTerm& t : terms) sum += t.bytes;
  return sum;
}

double ResourceEstimate::seconds() const {
  double sum = 0.0;
  for (const ResourceTerm& t : terms) sum += t.seconds;
  return sum;
}

const ResourceTerm& ResourceEstimate::Largest() const {
  return *std::max_element(terms.begin(), terms.end(),
                           [](const auto& a, const auto& b) { return a.bytes < b.bytes; });
}

const ResourceTerm& ResourceEstimate::Slowest() const {
  return *std::max_element(terms.begin(), terms.end(),
                           [](const auto& a, const auto& b) { return a.seconds < b.seconds; });
}

double PhysicalMemoryBytes() {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return 0.0;
  return static_cast<double>(pages) * static_cast<double>(page);
}

ResourceBudget EnvironmentBudget() {
  if (const char* env = std::getenv("METABEAM_MAX_MEMORY"); env && *env) {
    return {ParseByteSize(env, "METABEAM_MAX_MEMORY"), fmt::format("METABEAM_MAX_MEMORY={}", env)};
  }
  return DefaultResourceBudget();
}

ResourceBudget DefaultResourceBudget() {
  const double physical = PhysicalMemoryBytes();
  if (!(physical > 0.0)) {
    return {kFallbackBudgetBytes,
            fmt::format("the default of {} (the physical memory could not be read)",
                        FormatBytes(kFallbackBudgetBytes))};
  }
  return {kDefaultMemoryFraction * physical,
          fmt::format("half of the {} of physical memory", FormatBytes(physical))};
}

double ParseByteSize(const std::string& text, const std::string& option) {
  auto fail = [&]() -> double {
    throw std::invalid_argument(fmt::format(
        "{} must be a size such as 8G, 500M or 64K (bytes; K, M, G, T = 10^3, 10^6, 10^9, "
        "10^12); got '{}'.",
        option, text));
  };
  std::string body = text;
  if (!body.empty() && (body.back() == 'B' || body.back() == 'b')) body.pop_back();
  double scale = 1.0;
  if (!body.empty()) {
    switch (body.back()) {
      case 'k':
      case 'K':
        scale = 1e3;
        break;
      case 'm':
      case 'M':
        scale = 1e6;
        break;
      case 'g':
      case 'G':
        scale = 1e9;
        break;
      case 't':
      case 'T':
        scale = 1e12;
        break;
      default:
        break;
    }
    if (scale != 1.0) body.pop_back();
  }
  if (body.empty() || body.find_first_not_of("0123456789.eE+-") != std::string::npos) fail();
  size_t used = 0;
  double value = 0.0;
  try {
    value = std::stod(body, &used);
  } catch (const std::exception&) {
    fail();
  }
  if (used != body.size() || !std::isfinite(value) || !(value > 0.0) ||
      !std::isfinite(value * scale)) {
    fail();
  }
  return value * scale;
}

std::string FormatBytes(double bytes) {
  if (bytes >= 1e12) return fmt::format("{:.3g} TB", bytes / 1e12);
  if (bytes >= 1e9) return fmt::format("{:.3g} GB", bytes / 1e9);
  if (bytes >= 1e6) return fmt::format("{:.3g} MB", bytes / 1e6);
  if (bytes >= 1e3) return fmt::format("{:.3g} kB", bytes / 1e3);
  return fmt::format("{:.0f} B", bytes);
}

std::string FormatSeconds(double seconds) {
  if (seconds >= 2.0 * 86400.0) return fmt::format("{:.3g} days", seconds / 86400.0);
  if (seconds >= 2.0 * 3600.0) return fmt::format("{:.3g} h", seconds / 3600.0);
  if (seconds >= 120.0) return fmt::format("{:.3g} min", seconds / 60.0);
  return fmt::format("{:.2g} s", seconds);
}

void CheckBudget(const ResourceEstimate& estimate, const ResourceBudget& budget) {
  if (estimate.terms.empty()) return;
  const double bytes = estimate.bytes();
  if (bytes <= budget.bytes) return;
  const ResourceTerm& t = estimate.Largest();
  throw std::invalid_argument(fmt::format(
      "{} needs about {} for {} ({} = {}{}), more than the budget of {} ({}); lower the value, "
      "or raise the budget with {}.",
      t.driver, FormatBytes(bytes), estimate.command, t.what, FormatBytes(t.bytes),
      bytes - t.bytes >= 0.01 * bytes ? fmt::format("; the rest {}", FormatBytes(bytes - t.bytes))
                                      : "",
      FormatBytes(budget.bytes), budget.source, budget.raise_with));
}

std::optional<std::string> TimeNote(const ResourceEstimate& estimate, double threshold_s) {
  if (estimate.terms.empty()) return std::nullopt;
  const double seconds = estimate.seconds();
  if (!(seconds > threshold_s)) return std::nullopt;
  const ResourceTerm& t = estimate.Slowest();
  return fmt::format("{} will take about {} on one core ({}: {}).", estimate.command,
                     FormatSeconds(seconds), t.driver, t.what);
}

std::string ProjectDriver(const io::Project& project, const std::string& key,
                          const std::string& value) {
  return fmt::format("{}: {} = {}", io::KeyPlace(project, key), key, value);
}

// ---- sizes ----------------------------------------------------------------------------------

ModelSize SizeOfBeamModel(const io::Project& project, const beam::BeamSpec& spec,
                          const ResourceBudget* budget) {
  ModelSize size;
  const int n = spec.num_cells();
  size.cells = n;
  size.inputs = n + 1;   // Va1..Van, a_base
  size.outputs = n + 2;  // Vs1..Vsn, w_tip, a_tip
  const int filter_states = beam::SensorFilter::Of(spec.electrical, beam::PatchCapacitance(spec))
                                .ToStateSpace()
                                .num_states();
  try {
    // The mesh alone gives the DOFs (two per free node) and, with the minimum per cell or the
    // fixed count, a lower bound of the modes: enough to refuse a model whose assembly (dense
    // loads of D × n) or whose least state space is beyond the budget before either is built.
    size.dofs = 2 * (beam::BuildMesh(spec).num_nodes() - 1);
    // (A fixed count above the DOFs is the model's own error, reported when it is counted.)
    size.modes = std::clamp(spec.modes.count ? *spec.modes.count : spec.modes.min_per_cell * n, 1,
                            size.dofs);
    size.states = 2 * size.modes + n * filter_states;
    size.driver = ProjectDriver(project, spec.modes.count ? "modes.count" : "cells.count",
                                fmt::format("{}", spec.modes.count ? *spec.modes.count : n));
    size.driver += fmt::format(" (at least {} modes of {} DOFs, {} states)", size.modes, size.dofs,
                               size.states);
    if (budget) {
      ResourceEstimate least = EstimateModel(size);
      least.command = "the beam model";
      CheckBudget(least, *budget);
    }
    size.modes = beam::SelectedModeCount(spec);
  } catch (const beam::SpecError& e) {
    throw std::invalid_argument(fmt::format("{}: {}", project.path, e.what()));
  }
  size.states = 2 * size.modes + n * filter_states;
  // The mode count follows modes.count, the cutoff (× analysis.f_stop_hz, or f_s for the
  // experiment's model) or the minimum per cell: name the one that set it.
  std::string driver;
  if (spec.modes.count) {
    driver = ProjectDriver(project, "modes.count", fmt::format("{}", *spec.modes.count));
  } else if (size.modes == spec.modes.min_per_cell * n && n > 1) {
    driver = ProjectDriver(project, "cells.count", fmt::format("{}", n));
  } else if (spec.modes.frequency_of_interest_hz == project.analysis.f_stop_hz) {
    driver = ProjectDriver(project, "analysis.f_stop_hz",
                           fmt::format("{:g}", project.analysis.f_stop_hz));
  } else {
    driver = ProjectDriver(project, "digital.fs_hz",
                           fmt::format("{:g}", project.experiment.digital.fs_hz));
  }
  size.driver = fmt::format("{} ({} modes of {} DOFs, {} states)", driver, size.modes, size.dofs,
                            size.states);
  return size;
}

ModelSize SizeOfPlant(const lti::Plant& plant, const std::string& file) {
  ModelSize size;
  size.cells = plant.num_cells();
  size.inputs = plant.state_space().num_inputs();
  size.outputs = plant.state_space().num_outputs();
  size.states = plant.state_space().num_states();
  size.driver = fmt::format("plant file '{}' ({} states, {} cells)", file, size.states, size.cells);
  return size;
}

ModelSize SizeOfLoopPlant(const control::LoopPlant& plant, const std::string& name) {
  if (plant.has_state_space()) return SizeOfPlant(plant.model(), name);
  ModelSize size;
  size.cells = size.inputs = size.outputs = plant.num_cells();
  size.grid_points = plant.measured()->num_frequencies();
  size.driver = fmt::format("measured FRF '{}'", name);
  return size;
}

ModelSize SizeOfProjectPlant(const io::Project& project, const ResourceBudget* budget) {
  if (project.beam) return SizeOfBeamModel(project, *project.beam, budget);
  if (project.measured_plant) {
    // The readers bound what they read (docs/reliability.md); the sizes are the file's.
    const io::MeasuredPlantConfig& m = *project.measured_plant;
    Measurement read;
    try {
      read = ReadMeasurement(m.frf, m.sensors, m.actuators);
    } catch (const std::invalid_argument& e) {
      // As LoadProjectPlant places it: at the key, with the file.
      const std::string what = e.what();
      throw std::invalid_argument(fmt::format(
          "{}: plant.frf: {}", io::KeyPlace(project, "plant.frf"),
          what.find(m.frf) != std::string::npos ? what : fmt::format("{}: {}", m.frf, what)));
    }
    ModelSize size;
    size.cells = static_cast<int>(std::min(read.matrix.outputs.size(), read.matrix.inputs.size()));
    size.outputs = static_cast<int>(read.matrix.outputs.size());
    size.inputs = static_cast<int>(read.matrix.inputs.size());
    // A fitted model has at most the automatic order's largest count of poles per input.
    size.states = m.model == "fit" ? sysid::VectorFitOptions{}.max_order * size.inputs : 0;
    size.driver = fmt::format("measured FRF '{}' ({} × {} channels, {} points)", m.frf,
                              size.outputs, size.inputs, read.matrix.response.num_frequencies());
    if (m.model == "none") size.grid_points = read.matrix.response.num_frequencies();
    return size;
  }
  return SizeOfPlant(io::ReadPlantJson(project.plant_file), project.plant_file);
}

// ---- per command ----------------------------------------------------------------------------

// The plant's state space: the modal, the assembled and the filtered realization, S² each.
ResourceTerm StateSpaceTerm(const ModelSize& size) {
  ResourceTerm t;
  t.bytes = 3.0 * static_cast<double>(size.states) * size.states * kDoubleBytes;
  t.driver = size.driver;
  t.what = fmt::format("the state space: 3 × {}² × 8 B", size.states);
  return t;
}

ResourceEstimate EstimateModel(const ModelSize& size) {
  ResourceEstimate e;
  e.command = "the plant";
  if (size.dofs > 0) {
    const double D = size.dofs, N = size.modes;
    const double ncv = std::min(D, std::max(2.0 * N + 1.0, N + 20.0));
    ResourceTerm t;
    t.driver = size.driver;
    if (D <= 80 || ncv >= D) {
      t.bytes = 4.0 * D * D * kComplexBytes;
      t.seconds = 30.0 * D * D * D / kFlopsPerSecond;
      t.what = fmt::format("the dense eigenproblem of all {} DOFs: 4 × {}² × 16 B", size.dofs,
                           size.dofs);
    } else {
      t.bytes = D * ncv * kDoubleBytes * 2.0 + D * N * kDoubleBytes * 2.0 + D * 200.0;
      t.what = fmt::format(
          "the Lanczos basis and the mode shapes: {} DOFs × ({} + {}) × 16 B, and the sparse "
          "matrices",
          size.dofs, Count(ncv), size.modes);
    }
    e.Add(t);
    // The assembly's dense loads and sensor rows, and the twin's loads, outputs and static
    // solutions: about 5 arrays of D × (n + 1).
    ResourceTerm loads;
    loads.bytes = 5.0 * D * (size.cells + 1.0) * kDoubleBytes;
    loads.driver = size.driver;
    loads.what =
        fmt::format("the loads and sensor rows: 5 × {} DOFs × {} × 8 B", size.dofs, size.cells + 1);
    e.Add(loads);
  }
  e.Add(StateSpaceTerm(size));
  return e;
}

ResourceEstimate EstimateFullResponse(const ModelSize& size, double frequencies,
                                      const std::string& driver) {
  ResourceEstimate e = EstimateModel(size);
  e.command = "the frequency response";
  const double channels = static_cast<double>(size.outputs) * size.inputs;
  ResourceTerm t;
  t.bytes = frequencies * channels * (kComplexBytes + 2.0 * kCsvBytesPerNumber);
  t.seconds = frequencies * size.states * channels * 8.0 / kFlopsPerSecond;
  t.driver = driver;
  t.what = fmt::format("the response and its CSV: {} frequencies × {} × {} channels × {} B",
                       Count(frequencies), size.outputs, size.inputs,
                       Count(kComplexBytes + 2.0 * kCsvBytesPerNumber));
  e.Add(t);
  return e;
}

ResourceEstimate EstimateLoop(const ModelSize& size) {
  ResourceEstimate e;
  e.command = "the stability analysis";
  e.Add(LoopTerm(size, 1.0 + GainLimitEigenSolves(), "closed-loop poles and the gain limit"));
  e.Add(StateSpaceTerm(size));
  return e;
}

ResourceEstimate EstimateTransmissibility(const ModelSize& size, double frequencies,
                                          const std::string& driver) {
  ResourceEstimate e = EstimateLoop(size);
  e.command = "the transmissibility";
  // The response is evaluated and written kTransmissibilityPiece frequencies at a time
  // (WriteTransmissibilityCsv): memory for one piece and its CSV text, time for all of them.
  const double piece = std::min<double>(frequencies, kTransmissibilityPiece);
  ResourceTerm t = LoopResponseTerm(size, piece, driver);
  t.seconds *= frequencies / std::max(piece, 1.0);
  t.bytes += piece * 5.0 * kCsvBytesPerNumber;
  // The grid itself, held whole.
  t.bytes += frequencies * kDoubleBytes;
  t.what += fmt::format(", {} frequencies at a time, and the grid ({} × 8 B)", Count(piece),
                        Count(frequencies));
  e.Add(t);
  return e;
}

ResourceEstimate EstimateKeptLoop(const ModelSize& size, double frequencies,
                                  const std::string& driver) {
  ResourceEstimate e = EstimateLoop(size);
  e.command = "the kept loop response";
  e.Add(LoopResponseTerm(size, frequencies, driver));
  return e;
}

ResourceEstimate EstimateDesign(const io::Project& given, const ModelSize& size, double targets,
                                const std::string& targets_driver) {
  const io::Project project = OnPlantGrid(given, size);
  ResourceEstimate e = EstimateModel(size);
  e.command = "the design";
  e.Add(LoopResponseTerm(size, project.analysis.points, PointsDriver(project, size)));
  // Per target: the gain limits (twice, with and without the sensor high-pass) and the
  // design's evaluations on the grid.
  ResourceTerm per_target =
      TableTerm(targets, DesignResultBytes(project), targets_driver, "one design per target");
  const double s = size.states + 2.0 * size.cells;
  per_target.seconds =
      targets * 2.0 * GainLimitEigenSolves() * kEigenFlopsPerCube * s * s * s / kFlopsPerSecond;
  per_target.what +=
      fmt::format(", and 2 gain-limit searches of {} eigenvalue problems of {} states each",
                  Count(GainLimitEigenSolves()), Count(s));
  e.Add(per_target);
  e.Add(LoopTerm(size, 1.0, "closed-loop poles"));
  return e;
}

ResourceEstimate EstimateSweep(const io::Project& given, const ModelSize& size, double gains,
                               double zetas, double targets, bool curves,
                               const std::string& points_driver) {
  const io::Project project = OnPlantGrid(given, size);
  ResourceEstimate e = EstimateModel(size);
  e.command = "the sweep";
  e.Add(LoopResponseTerm(size, project.analysis.points, PointsDriver(project, size)));
  const double points = gains * zetas * targets;
  double each = DesignResultBytes(project);
  // The CSV and JSON text of a point's row: about 10 numbers a band column group.
  each += (8.0 + 6.0 * 3.0 * static_cast<double>(project.analysis.thresholds_db.size())) *
          kCsvBytesPerNumber * 3.0;
  if (curves) each += project.analysis.points * (kComplexBytes + 3.0 * kCsvBytesPerNumber);
  ResourceTerm t = TableTerm(
      points, each, points_driver,
      fmt::format("{} gains × {} dampings × {} targets, each point's metrics{} and its rows",
                  Count(gains), Count(zetas), Count(targets), curves ? ", curve" : ""));
  const double s = size.states + 2.0 * size.cells;
  t.seconds =
      gains * zetas * targets * project.analysis.points * size.cells * 40.0 / kFlopsPerSecond +
      zetas * targets * GainLimitEigenSolves() * kEigenFlopsPerCube * s * s * s / kFlopsPerSecond;
  e.Add(t);
  return e;
}

ResourceEstimate EstimateSimulation(const io::Project& project, const ModelSize& size,
                                    double duration_s, bool record_commands, bool time_series_csv,
                                    const std::string& duration_driver) {
  ResourceEstimate e = EstimateModel(size);
  e.command = "the simulation";
  const double fs = project.experiment.digital.fs_hz;
  const double samples = std::ceil(duration_s * fs);
  const double n = size.cells;
  // The excitation, the injected record and the sensors, with the commands when recorded; the
  // estimation's copies of one input and one output; with a CSV, its text.
  double channels = 2.0 + n + (record_commands ? n : 0.0) + 2.0;
  double each = channels * kDoubleBytes;
  if (time_series_csv) each += (2.0 + 2.0 * n) * kCsvBytesPerNumber;
  ResourceTerm t;
  t.bytes = samples * each;
  // Each sample: the discrete plant's update and the controllers. A beam model steps in
  // decoupled 2 × 2 blocks with n inputs and outputs (digital::LoopKernel); a plant file
  // without modal form steps a dense Φ.
  const double S = size.states;
  const double per_sample =
      (size.dofs > 0 ? S * (4.0 * n + 4.0) : 2.0 * S * S + 4.0 * S * n) + 40.0 * n;
  t.seconds = samples * per_sample / kFlopsPerSecond;
  t.driver = fmt::format("{} at digital.fs_hz = {:g}", duration_driver, fs);
  t.what = fmt::format("the time series: {} samples × {} B", Count(samples), Count(each));
  e.Add(t);
  if (project.experiment.excitation.input == digital::ExcitationInput::kBase) {
    // The shaker: the plant stepped M times per sample with the base and the tip (n + 1 inputs
    // and outputs), the raw accelerations and the signal at M f_s, the readings and the
    // estimation's copies at f_a; the anti-aliasing filter's taps per reading.
    const digital::AccelerometerSpec& a = project.experiment.accelerometers;
    const double M = a.steps_per_loop_sample(), R = a.rate_multiple;
    const double taps = static_cast<double>(digital::AntiAliasingTaps(a.oversample).size());
    ResourceTerm b;
    b.bytes = samples * (3.0 * M + 4.0 * R) * kDoubleBytes;
    const double per_step = size.dofs > 0 ? S * (4.0 * (n + 1) + 4.0) : 2.0 * S * S;
    b.seconds = samples * (M * per_step + 4.0 * R * taps) / kFlopsPerSecond;
    b.driver =
        fmt::format("{} at accelerometers.rate_multiple × oversample = {:g}", duration_driver, M);
    b.what = fmt::format("the base excitation: {} plant steps", Count(samples * M));
    e.Add(b);
  }
  // The prediction on the estimation's frequency bins.
  const double bins = project.experiment.welch.segment_length / 2.0 + 1.0;
  e.Add(
      LoopResponseTerm(size, bins,
                       ProjectDriver(project, "estimation.segment_length",
                                     fmt::format("{}", project.experiment.welch.segment_length))));
  e.Add(LoopTerm(size, 1.0 + GainLimitEigenSolves(), "the loop's stability and gain limit"));
  return e;
}

ResourceEstimate EstimateRun(const io::Project& given, const ModelSize& size,
                             const std::optional<ModelSize>& experiment_size) {
  const io::Project project = OnPlantGrid(given, size);
  ResourceEstimate e =
      EstimateDesign(project, size, static_cast<double>(project.analysis.targets_hz.size()),
                     ProjectDriver(project, "analysis.targets_hz",
                                   fmt::format("[{} values]", project.analysis.targets_hz.size())));
  e.command = "the run";
  // The report's figures keep a curve per target and per swept point.
  const double curves = static_cast<double>(project.analysis.targets_hz.size()) * 12.0;
  e.Add(TableTerm(curves, project.analysis.points * kComplexBytes * 4.0,
                  PointsDriver(project, size), "the report's curves"));
  if (experiment_size) {
    const ResourceEstimate sim = EstimateSimulation(
        project, *experiment_size, project.experiment.excitation.duration_s, true, false,
        ProjectDriver(project, "excitation.duration_s",
                      fmt::format("{:g}", project.experiment.excitation.duration_s)));
    for (const ResourceTerm& t : sim.terms) e.Add(t);
    // The shaker experiment beside it (a beam model has the base and the tip).
    if (project.beam &&
        project.experiment.excitation.input == digital::ExcitationInput::kActuator) {
      io::Project shaker = project;
      shaker.experiment.excitation.input = digital::ExcitationInput::kBase;
      const ResourceEstimate base = EstimateSimulation(
          shaker, *experiment_size, project.experiment.excitation.duration_s, true, false,
          ProjectDriver(project, "excitation.duration_s",
                        fmt::format("{:g}", project.experiment.excitation.duration_s)));
      for (const ResourceTerm& t : base.terms) e.Add(t);
    }
  }
  return e;
}

ResourceEstimate EstimateIdentify(double frequencies, int outputs, int inputs, int order,
                                  const std::string& order_driver) {
  ResourceEstimate e;
  e.command = "the fit";
  const double F = frequencies, P = static_cast<double>(outputs) * inputs, N = order;
  ResourceTerm fit;
  fit.bytes = F * kComplexBytes * (3.0 * P + 4.0 * (N + 2.0));
  fit.driver = order_driver;
  fit.what = fmt::format(
      "the measurement, its weights and the fit's bases: {} frequencies × (3 × {} entries + 4 × "
      "({} + 2)) × 16 B",
      Count(F), Count(P), order);
  e.Add(fit);
  const double states = N * inputs;
  ResourceTerm realization;
  realization.bytes = 3.0 * states * states * kDoubleBytes;
  realization.driver = order_driver;
  realization.what =
      fmt::format("the realization: 3 × ({} poles × {} inputs)² × 8 B", order, inputs);
  e.Add(realization);
  return e;
}

}  // namespace metabeam::study
