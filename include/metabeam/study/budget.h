#pragma once
// How much memory (and, where it is large, how much time) a command will take, estimated from
// the sizes that drive it — cells, finite-element DOFs, modes, states, frequencies, targets,
// sweep points, samples — before any of the work starts, and checked against a budget.
//
// The estimates follow the data structures the commands allocate (docs/reliability.md, "Limits"):
//
// | work                          | bytes                                                    |
// |-------------------------------|----------------------------------------------------------|
// | beam model, Lanczos route     | D × (2N + 1) × 8 × 2 (Krylov basis, vectors) + D × N × 8 |
// | beam model, dense route       | D² × 16 × 4 (K, M, vectors, work in extended precision)  |
// | plant state space             | S² × 8 × 3 (modal, assembled, filtered)                  |
// | closed-loop poles             | (S + 2n)² × 8 × 4 (A, balanced, Hessenberg, work)        |
// | loop response on a grid       | F × 16 × (5 n² + 3 n + 4 + 6 n) (G, engine, tip paths)   |
// | full response on a grid       | F × p × m × 16 (+ the CSV text, F × p × m × 50)          |
// | sweep                         | P × (point + bands) (+ F × 16 per point with curves)     |
// | sampled-data experiment       | T × (2 n + 2) × 8 (signal, sensors, commands)            |
//
// (D DOFs, N modes, S states, n cells, F frequencies, p × m channels, P points, T samples.)

#include <optional>
#include <string>
#include <vector>

#include "metabeam/control/loop_plant.h"
#include "metabeam/io/project.h"
#include "metabeam/lti/plant.h"

namespace metabeam::study {

/// One contribution to an estimate: what it is, how large it is and the input that sets it.
struct ResourceTerm {
  double bytes = 0.0;    ///< memory, B
  double seconds = 0.0;  ///< wall time on one core, s (0: small or not estimated)
  /// The key or option whose value sets the size, with that value and, for a project key, its
  /// place: "seed.toml:93: analysis.points = 10000000".
  std::string driver;
  /// How the bytes follow from the sizes: "G at every frequency: 10000000 × 7 × 7 × 16 B".
  std::string what;
};

/// The estimate for one command: the sum of its terms.
struct ResourceEstimate {
  std::string command;  ///< e.g. "design"
  std::vector<ResourceTerm> terms;

  double bytes() const;    ///< sum of the terms' bytes
  double seconds() const;  ///< sum of the terms' seconds
  /// The term with the most bytes (the one a message names). @pre !terms.empty()
  const ResourceTerm& Largest() const;
  /// The term with the most seconds. @pre !terms.empty()
  const ResourceTerm& Slowest() const;
  void Add(ResourceTerm term) { terms.push_back(std::move(term)); }
};

/// The memory a command may use.
struct ResourceBudget {
  double bytes = 0.0;  ///< > 0
  /// Where it came from, for messages: "--max-memory 8G", "METABEAM_MAX_MEMORY=8G", or "half of
  /// the 16 GB of physical memory".
  std::string source;
  /// How a user raises it, for the message of a refused estimate.
  std::string raise_with = "--max-memory SIZE or METABEAM_MAX_MEMORY";
};

/// The machine's physical memory, B (sysconf), or 0 if it cannot be read.
double PhysicalMemoryBytes();

/// The default budget: kDefaultMemoryFraction of the physical memory, or kFallbackBudgetBytes
/// where that cannot be read.
ResourceBudget DefaultResourceBudget();
inline constexpr double kDefaultMemoryFraction = 0.5;
/// The budget METABEAM_MAX_MEMORY sets ("8G", as ParseByteSize reads it), or the default.
/// @throws std::invalid_argument naming the variable for a value ParseByteSize refuses.
ResourceBudget EnvironmentBudget();
inline constexpr double kFallbackBudgetBytes = 4e9;

/// A size such as "8G", "500M", "1.5G", "64K", "2T" or "1000000" (bytes), with an optional "B"
/// ("8GB"); K, M, G, T are 10³, 10⁶, 10⁹, 10¹² bytes. The value must be finite and > 0.
/// @throws std::invalid_argument naming `option` and the text otherwise.
double ParseByteSize(const std::string& text, const std::string& option);

/// "4.7 GB", "512 MB", "12 kB", "800 B" (decimal units, as ParseByteSize reads them).
std::string FormatBytes(double bytes);
/// "40 s", "12 min", "3.5 h".
std::string FormatSeconds(double seconds);

/// @throws std::invalid_argument if the estimate exceeds the budget, with a message naming the
///         driver of the largest term, the estimate with how it follows from the sizes, the
///         budget and how to raise it:
///         "seed.toml:93: analysis.points = 10000000 needs about 50 GB (G at every frequency
///         ...), more than the budget of 8 GB (--max-memory 8G); raise it with --max-memory."
void CheckBudget(const ResourceEstimate& estimate, const ResourceBudget& budget);

/// A note for stderr when the estimate's time exceeds `threshold_s` ("stability: about 2.3 h
/// (plant.file 'big.json' = 5000 states: closed-loop poles ...)"), or nothing.
std::optional<std::string> TimeNote(const ResourceEstimate& estimate, double threshold_s = 10.0);

// ---- sizes ----------------------------------------------------------------------------------

/// The sizes of a plant before it is built: from a beam model's mesh and mode count, or from a
/// plant (file).
struct ModelSize {
  int cells = 0;    ///< n
  int inputs = 0;   ///< m (actuators and disturbances)
  int outputs = 0;  ///< p (sensors and performance outputs)
  int states = 0;   ///< S
  int dofs = 0;     ///< D, beam models only (0 for a plant file)
  int modes = 0;    ///< N, beam models only
  /// A measured plant without a model: its grid's frequencies, which replace analysis.points
  /// in the estimates (0 otherwise).
  int grid_points = 0;
  /// The input that sets S, with its place: "seed.toml:18: cells.count = 7" or
  /// "plant file 'p.json' (5000 states)".
  std::string driver;
};

/// The sizes of the project's plant (for a beam model, of `spec`; the default is the project's
/// [beam]). A beam model's mesh is built and its modes counted (the count assembles the model:
/// dense loads of D × n and a sparse factorization); a plant file is read. With a `budget`, a
/// beam model is first checked against it with the sizes its mesh gives (the DOFs, and the
/// fixed mode count or the minimum per cell), before the model is assembled.
/// @throws std::invalid_argument as io::ReadPlantJson or the beam model do, or as CheckBudget.
ModelSize SizeOfProjectPlant(const io::Project& project, const ResourceBudget* budget = nullptr);
ModelSize SizeOfBeamModel(const io::Project& project, const beam::BeamSpec& spec,
                          const ResourceBudget* budget = nullptr);
/// The sizes of a plant read from `file` (for the driver text).
ModelSize SizeOfPlant(const lti::Plant& plant, const std::string& file);
/// The sizes of a loop plant: SizeOfPlant for a model, the cells and the measured grid for a
/// measured response. `name` stands for the plant in the driver text.
ModelSize SizeOfLoopPlant(const control::LoopPlant& plant, const std::string& name);

// ---- per command ----------------------------------------------------------------------------

/// Building the plant (`modes`, `model`, `export`): the beam model's eigenproblem and the
/// state space.
ResourceEstimate EstimateModel(const ModelSize& size);

/// The full response of every channel on `frequencies` points, and its CSV (`model --f-hz`).
ResourceEstimate EstimateFullResponse(const ModelSize& size, double frequencies,
                                      const std::string& driver);

/// Closed-loop poles and the gain limit (`stability`; also part of the others).
ResourceEstimate EstimateLoop(const ModelSize& size);

/// `transmissibility`: the loop and the loop response on `frequencies` points.
ResourceEstimate EstimateTransmissibility(const ModelSize& size, double frequencies,
                                          const std::string& driver);

/// A loop response kept whole on `frequencies` points with the closed-loop engine's caches
/// (the Python package's ClosedLoop, the tuner): the loop and the response.
ResourceEstimate EstimateKeptLoop(const ModelSize& size, double frequencies,
                                  const std::string& driver);

/// `design` (and `cells`, with one target): the plant, the response on the analysis grid, and
/// per target the design and the gain limits. `targets_driver` names where the targets come
/// from ("--fc-hz" or the project's analysis.targets_hz).
ResourceEstimate EstimateDesign(const io::Project& project, const ModelSize& size, double targets,
                                const std::string& targets_driver);

/// `sweep`: as design's setup, plus every point (gains × dampings × targets) and with
/// `curves` each point's x_n/x_j.
ResourceEstimate EstimateSweep(const io::Project& project, const ModelSize& size, double gains,
                               double zetas, double targets, bool curves,
                               const std::string& points_driver);

/// `simulate`: the experiment's plant (`size`, modes up to the sampling rate) and the time
/// series of `duration_s` × f_s samples; `record_commands` keeps the commands (a time series)
/// and with `time_series_csv` its text.
ResourceEstimate EstimateSimulation(const io::Project& project, const ModelSize& size,
                                    double duration_s, bool record_commands, bool time_series_csv,
                                    const std::string& duration_driver);

/// `run`: design of every target, the sweeps of the report, and with `experiment` the
/// sampled-data experiment on `experiment_size`.
ResourceEstimate EstimateRun(const io::Project& project, const ModelSize& size,
                             const std::optional<ModelSize>& experiment_size);

/// `identify`: vector fitting of a measured p × m FRF on `frequencies` points with up to
/// `order` poles: the measurement and its weights, the fit's bases (F × (order + 2) per
/// entry's least-squares problem) and the realization of up to order × m states.
ResourceEstimate EstimateIdentify(double frequencies, int outputs, int inputs, int order,
                                  const std::string& order_driver);

/// The place and value of a project key for an estimate's driver: "seed.toml:93:
/// analysis.points = 10000000" (the line where the key was given, or the file alone for a
/// default).
std::string ProjectDriver(const io::Project& project, const std::string& key,
                          const std::string& value);

}  // namespace metabeam::study
