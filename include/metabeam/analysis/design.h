#pragma once
/// @file
/// Controller design for a targeted bandgap, and which cells matter (seed paper §3).

#include <array>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "metabeam/analysis/sweep.h"
#include "metabeam/control/resonant_low_pass.h"

namespace metabeam::analysis {

/// The mean of A(ω) over [lo_hz, hi_hz], trapezoidal on the grid points inside (dB).
/// @throws std::invalid_argument if no grid point lies inside.
double MeanAttenuationDb(const lti::FrequencyGrid& grid, const Eigen::VectorXd& a_db, double lo_hz,
                         double hi_hz);

/// What the design helper aims for.
///
/// Objective: maximize the attenuation of the end-to-end ratio, i.e. minimize the mean of A(ω)
/// over [band_lo_hz, band_hi_hz], subject to stability with a margin: the chosen gains times
/// 1/margin must still be stable (the gains are `margin` × the true limit along their
/// direction). Identical controllers: ζ is searched on a log grid in [zeta_min, zeta_max] and
/// refined by golden section, with g = margin × the true limit at that ζ. Per cell: starting
/// from the identical design, each g_i is moved by factors of 1.25 (coordinate search) and the
/// whole vector rescaled back to the margin; a move is kept if it lowers the mean. A design whose
/// bands hold a lightly damped closed-loop pole (BandgapOptions::light_damping) is not eligible.
///
/// This struct is the one home of the design defaults (the project file, the CLI and the
/// study start from it):
///
// clang-format off
/// | field          | default          | source                                          |
/// |----------------|------------------|-------------------------------------------------|
/// | margin         | 0.5              | docs/theory.md §10: half the limit (assumption) |
/// | zeta_min, _max | 0.02, 0.5        | assumption: light to heavy controller damping   |
/// | zeta_points    | 9                | assumption: log grid before the golden section  |
/// | band_lo/hi_hz  | BandWindow × f_c | bandgap.h                                       |
/// | bandgap        | BandgapOptions{} | thresholds and light damping (bandgap.h)        |
/// | max_spillover_db | +6 dB          | assumption: at most twice the open-loop amplitude (docs/theory.md §6.5) |
/// | spillover_lo/hi  | 0.5, 2 (× f_c) | assumption: an octave either side of f_c, where the controllers' resonance acts (§6.5) |
// clang-format on
///
/// The spillover limit: a candidate's spillover, the largest A(ω) of the end-to-end ratio over
/// [spillover_lo f_c, spillover_hi f_c] outside [band_lo_hz, band_hi_hz] (SpilloverDb), must not
/// exceed max_spillover_db. Where the gains at the margin exceed it, the gains are lowered
/// along their direction (bisection on the fraction of the limit, assuming the spillover grows
/// with the gain) to the largest fraction that meets it; +∞ turns the limit off.
struct DesignGoal {
  double fc_hz = 500.0;     ///< the controllers' f_c
  double band_lo_hz = 0.0;  ///< 0: BandWindow{}.band_lo × f_c
  double band_hi_hz = 0.0;  ///< 0: BandWindow{}.band_hi × f_c
  double margin = 0.5;      ///< fraction of the true gain limit
  double zeta_min = 0.02, zeta_max = 0.5;
  int zeta_points = 9;
  bool per_cell = false;
  Eigen::VectorXd signs;   ///< σ_i (one per cell)
  BandgapOptions bandgap;  ///< thresholds and window; fc_hz is set from fc_hz
  double max_spillover_db = 6.0;
  double spillover_lo = 0.5, spillover_hi = 2.0;
  /// @throws std::invalid_argument naming the field.
  void Validate(int cells) const;
};

/// The spillover of A(ω): its largest value over the grid points in [range_lo_hz, range_hi_hz]
/// outside [band_lo_hz, band_hi_hz], and where (dB, Hz); (0, 0) if no point is there.
std::pair<double, double> SpilloverDb(const lti::FrequencyGrid& grid, const Eigen::VectorXd& a_db,
                                      double band_lo_hz, double band_hi_hz, double range_lo_hz,
                                      double range_hi_hz);

/// Whether the design helper found a design. Only kDesigned carries laws and metrics.
enum class DesignStatus {
  kDesigned,          ///< a stable design at the margin
  kUnstableAtZero,    ///< the open loop is unstable: no gain gives a stable design
  kUnboundedLimit,    ///< the gain limit is unbounded along the gains: a margin has no meaning
  kNoStableDesign,    ///< no candidate at the margin was stable with valid bands
  kInsufficientData,  ///< a measured plant's grid cannot decide the gain limit (see message)
};
/// "designed", "unstable_at_zero", "unbounded_limit", "no_stable_design", "insufficient_data".
const char* ToString(DesignStatus status);

/// A design and what it achieves.
struct DesignChoice {
  DesignStatus status = DesignStatus::kNoStableDesign;
  std::string message;  ///< why there is no design (empty for kDesigned)
  bool designed() const { return status == DesignStatus::kDesigned; }
  std::vector<control::ResonantLowPass> laws;
  double zeta = 0.0;
  Eigen::VectorXd gains;
  /// The true limit along the chosen gains: stable for κ·g with κ < scale_limit (= 1/margin).
  double scale_limit = 0.0;
  double margin = 0.0;   ///< 1/scale_limit: the gains as a fraction of the limit
  double mean_db = 0.0;  ///< the objective: mean A over the band
  /// The spillover (DesignGoal's range) and where it lies; whether the limit lowered the gains
  /// below the margin.
  double spillover_db = 0.0, f_spillover_hz = 0.0;
  bool spillover_limited = false;
  double band_lo_hz = 0.0, band_hi_hz = 0.0;
  int evaluations = 0;  ///< designs evaluated
  DesignEvaluator::Result result;
};

/// One candidate of the design helpers: `direction` (its gains give the direction, its ζ and f_c
/// the law shape of each cell) scaled to goal.margin of its true limit, its gains lowered where
/// the spillover exceeds goal.max_spillover_db over goal.spillover_lo … _hi × goal.fc_hz
/// (DesignGoal), and its objective, the mean A over [band_lo_hz, band_hi_hz].
struct MarginCandidate {
  DesignStatus status = DesignStatus::kDesigned;  ///< kDesigned when evaluated, else why not
  std::string reason;                             ///< kInsufficientData: why the data cannot
  std::vector<control::ResonantLowPass> laws;     ///< at the chosen fraction of the limit
  double scale_limit = 0.0;                       ///< 1/fraction
  /// The objective; +∞ where the candidate is unstable, has an invalid band, or no gain meets
  /// the spillover limit.
  double mean_db = std::numeric_limits<double>::infinity();
  double spillover_db = 0.0, f_spillover_hz = 0.0;
  bool spillover_limited = false;
  DesignEvaluator::Result result;
  int evaluations = 0;
};
/// @throws std::invalid_argument if the direction's gains are all zero.
MarginCandidate DesignAtMargin(const DesignEvaluator& evaluator,
                               const std::vector<control::ResonantLowPass>& direction,
                               const DesignGoal& goal, double band_lo_hz, double band_hi_hz);

/// Runs the design helper. That no design exists is an outcome (`status`, `message`), not an
/// error. @throws std::invalid_argument if the goal is invalid.
DesignChoice DesignController(const DesignEvaluator& evaluator, const DesignGoal& goal);

/// The attenuation each cell's controller contributes.
struct CellContribution {
  int cell = 0;          ///< 1-based
  bool stable = false;   ///< with this cell's controller off
  double mean_db = 0.0;  ///< mean A over the band with it off
  double lost_db = 0.0;  ///< mean with it off − mean with all on (> 0: attenuation lost)
  /// The same for the tip metric (w_tip/a_base), if the plant has those channels.
  double tip_mean_db = 0.0, tip_lost_db = 0.0;
  /// The mean with it off and the loss, per Metric (index static_cast<int>(metric)); entries of
  /// a metric the plant lacks are 0.
  std::array<double, kMetricCount> metric_mean_db{}, metric_lost_db{};
};

/// Whether the cell importance could be measured.
enum class CellImportanceStatus {
  kAnalyzed,        ///< the design is stable; every cell was switched off in turn
  kUnstableDesign,  ///< the design itself is unstable: there is no attenuation to lose
};
/// "analyzed", "unstable_design".
const char* ToString(CellImportanceStatus status);

/// What AnalyzeCellImportance measured: the mean attenuation with every controller on, and
/// each cell's contribution (empty when the design itself is unstable).
struct CellImportance {
  CellImportanceStatus status = CellImportanceStatus::kUnstableDesign;
  double mean_db = 0.0;  ///< all controllers on
  bool has_tip = false;
  double tip_mean_db = 0.0;  ///< all on, tip metric
  /// All on, per Metric; has_metric says which the plant has (the tip needs a beam model).
  std::array<double, kMetricCount> metric_mean_db{};
  std::array<bool, kMetricCount> has_metric{};
  double band_lo_hz = 0.0, band_hi_hz = 0.0;
  std::vector<CellContribution> cells;
  /// The stable cells, most important first by `metric` (the largest loss when switched off;
  /// ties by cell number), 1-based. @throws std::invalid_argument if the plant lacks the metric.
  std::vector<int> Ranking(Metric metric) const;
};

/// Switches each controller off in turn (gain 0) and measures the mean attenuation over
/// [band_lo_hz, band_hi_hz]. An unstable full design is reported by `status`
/// (kUnstableDesign, no cells). @throws std::invalid_argument if `laws` is empty or the band
/// holds no grid point.
CellImportance AnalyzeCellImportance(const DesignEvaluator& evaluator,
                                     const std::vector<control::ResonantLowPass>& laws,
                                     double band_lo_hz, double band_hi_hz);

/// The modes nearest to f_c: the highest below it and the lowest at or above it (0-based
/// indices into `frequencies_hz`, ascending; one index if f_c lies outside the modes).
std::vector<int> ModesNear(const Eigen::VectorXd& frequencies_hz, double fc_hz);

}  // namespace metabeam::analysis
