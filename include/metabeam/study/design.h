#pragma once
/// @file
/// What `metabeam design`, `sweep` and `cells` compute on a project: the controller design at
/// each target, sweeps of gain, damping and target, and which cells matter (seed paper §3).
/// Each takes the project's shared setup (plant, evaluator, signs) and returns its results
/// with a status; the front ends only print them.

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "metabeam/analysis/design.h"
#include "metabeam/analysis/graded.h"
#include "metabeam/analysis/sweep.h"
#include "metabeam/control/resonant_bank.h"
#include "metabeam/io/project.h"
#include "metabeam/study/project_plant.h"

namespace metabeam::study {

/// The project's plant, the evaluator on its analysis grid, the loop signs and the bandgap
/// options that design, sweep and cells share.
struct DesignSetup {
  /// Loads the project's plant and builds the evaluator.
  /// @throws std::invalid_argument if analysis.excitation is not a cell in 1…n−1 or
  ///         controller.sign does not fit the plant, naming the file and the key.
  explicit DesignSetup(io::Project project);

  io::Project project;  ///< as read
  ProjectPlant loaded;  ///< its plant (and twin)
  /// The plant's response on the [analysis] grid with the excitation of [analysis], shared by
  /// every evaluation (thread-safe).
  std::shared_ptr<const analysis::DesignEvaluator> evaluator;
  Eigen::VectorXd signs;  ///< σ_i (controller.sign, a list per cell, or the sign rule)
  /// The [analysis] band options at a target f_c.
  analysis::BandgapOptions BandgapAt(double fc_hz) const;
};

// ---- graded arrays --------------------------------------------------------------------------

/// The graded array for [band_lo_hz, band_hi_hz] against the best uniform design
/// (analysis::DesignGraded), with `goal`'s margin, ζ range and spillover limit, the project's
/// signs, and the project's gain rule as the direction (controller.gain_fraction/|G_ii^qs|, or
/// its gains). @throws std::invalid_argument naming the band or the project's zero gain.
analysis::GradedComparison DesignGradedBand(const DesignSetup& setup, analysis::DesignGoal goal,
                                            double band_lo_hz, double band_hi_hz);

// ---- design ---------------------------------------------------------------------------------

/// What `design` asks beyond the project.
struct DesignOptions {
  /// The targets f_c (Hz); empty: the project's analysis.targets_hz.
  std::vector<double> targets_hz;
  /// Margin, damping range and per-cell search (analysis::DesignGoal's defaults); fc_hz, the
  /// signs and the bandgap options are set per target from the project.
  analysis::DesignGoal goal;
  /// The objective's band in Hz, the same for every target; unset: the project's
  /// analysis.band × f_c.
  std::optional<std::pair<double, double>> band_hz;
  /// Called before each target with its f_c.
  std::function<void(double)> progress;
  /// @throws std::invalid_argument naming the field: every target > 0 and finite, the band
  ///         0 < lo < hi, and the goal's margin and damping range (DesignGoal::Validate).
  void Validate() const;
};

/// The gain limits of cell 1 of a design: how far the true limit lies below the quasi-static
/// one, and, for a beam model, how much of that the sensor's high-pass causes.
struct CellOneLimits {
  /// 1/|G_11^qs|; unset when the plant has no quasi-static gain (a pole at s = 0).
  std::optional<double> quasi_static_limit;
  double true_limit = 0.0;  ///< g_1 × the true scale limit
  /// The true limit of the same beam with an ideal sensor (WithoutSensorHighPass); unset for
  /// a plant file, or when that limit is not found.
  std::optional<double> true_limit_without_high_pass;
};

/// The design at one target.
struct TargetDesign {
  double fc_hz = 0.0;             ///< the target f_c, Hz
  analysis::DesignGoal goal;      ///< as used (band resolved)
  analysis::DesignChoice choice;  ///< status, laws, metrics
  CellOneLimits limits;           ///< set when choice.designed()
};

/// Designs each target. No design at a target is an outcome (choice.status).
/// @throws std::invalid_argument if the options are invalid (DesignOptions::Validate).
std::vector<TargetDesign> DesignTargets(const DesignSetup& setup, const DesignOptions& options);

/// The JSON `design --json` writes for one target.
nlohmann::json DesignJson(const TargetDesign& design, const Eigen::VectorXd& signs);

// ---- sweep ----------------------------------------------------------------------------------

/// What `sweep` asks.
struct SweepOptions {
  std::vector<double> gains, zetas;        ///< g (V/V) and ζ
  std::vector<double> fcs_hz;              ///< f_c (Hz); empty: the project's analysis.targets_hz
  bool keep_curves = false;                ///< keep each point's closed-loop x_n/x_j
  int threads = 0;                         ///< 0: the OpenMP default
  std::function<void(int, int)> progress;  ///< (done, total), from one thread at a time
};

/// The best stable point of one target by the preferred band's mean (PreferredBandIndex).
struct SweepBest {
  double fc_hz = 0.0;
  /// Index into SweepResult::points; -1: no stable point with a valid band.
  int point = -1;
};

/// A sweep's points and their summary.
struct SweepResult {
  analysis::SweepSpec spec;
  std::vector<analysis::SweepPoint> points;
  int stable = 0;               ///< stable points
  double seconds = 0.0;         ///< wall time of the sweep
  int preferred = 0;            ///< index of the band the summary quotes (bandgap thresholds)
  std::vector<SweepBest> best;  ///< one per target, in the order of spec.fcs_hz
};

/// Runs the sweep. @throws std::invalid_argument for an invalid spec.
SweepResult RunProjectSweep(const DesignSetup& setup, const SweepOptions& options);

/// The table `sweep.csv`: one row per point (gain, ζ, f_c, stability, limit, margin, depth,
/// and per threshold the band's edges, mean, relative width, spillover and validity; the same
/// for the tip metric when the plant has it).
std::string SweepTableCsv(const DesignSetup& setup, const SweepResult& sweep);
/// `curves.csv`: f_hz, the open-loop ratio, and each point's closed-loop ratio (empty cells
/// for an unstable point). Needs keep_curves.
std::string SweepCurvesCsv(const DesignSetup& setup, const SweepResult& sweep);
/// `sweep.json`: the project, the signs, the thresholds and one entry per point.
nlohmann::json SweepJson(const DesignSetup& setup, const SweepResult& sweep);

// ---- cells ----------------------------------------------------------------------------------

/// Which cells matter at a target: the project's controllers at f_c, each switched off in turn.
struct CellsResult {
  double fc_hz = 0.0;
  control::ResonantBankSpec spec;  ///< the project's controller at f_c
  std::vector<control::ResonantLowPass> laws;
  double band_lo_hz = 0.0, band_hi_hz = 0.0;  ///< the project's band × f_c
  analysis::CellImportance importance;        ///< status kUnstableDesign: nothing measured
  /// The modes nearest f_c (0-based) with each cell's slope difference (beam model only).
  std::vector<int> modes_near;
};

/// @throws std::invalid_argument naming the field if fc_hz is not > 0, or if the band holds no
///         grid point.
CellsResult AnalyzeCells(const DesignSetup& setup, double fc_hz);

/// The JSON `cells --json` writes.
/// `rank_by` names the metric of the "ranking" (most important cell first).
nlohmann::json CellsJson(const DesignSetup& setup, const CellsResult& cells,
                         analysis::Metric rank_by = analysis::Metric::kRatio);

}  // namespace metabeam::study
