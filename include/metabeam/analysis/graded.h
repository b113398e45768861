#pragma once
/// @file
/// Graded ("rainbow") arrays for a wide band (the seed paper's outlook, "multi-dimensional
/// grading"): each cell's corner frequency f_c,i spread over the band, against the best uniform
/// design for the same band (docs/theory.md §6.9).

#include <string>
#include <vector>

#include "metabeam/analysis/design.h"

namespace metabeam::analysis {

/// One design for the band: per-cell f_c,i log-spaced from f_first (cell 1) to f_last (cell n)
/// (f_first = f_last: a uniform design), one ζ, the gains along the goal's direction at its
/// margin with the spillover limit (DesignAtMargin).
struct BandDesign {
  DesignStatus status = DesignStatus::kNoStableDesign;
  std::string message;  ///< why there is none (empty when designed)
  bool designed() const { return status == DesignStatus::kDesigned; }
  double f_first_hz = 0.0, f_last_hz = 0.0, zeta = 0.0;
  std::vector<control::ResonantLowPass> laws;
  double margin = 0.0;   ///< the gains as a fraction of their true limit
  double mean_db = 0.0;  ///< the objective: mean A of the ratio over the band
  double spillover_db = 0.0, f_spillover_hz = 0.0;
  bool spillover_limited = false;
  DesignEvaluator::Result result;
};

/// The best uniform design for [band_lo_hz, band_hi_hz] and the graded one.
struct GradedComparison {
  double band_lo_hz = 0.0, band_hi_hz = 0.0;
  BandDesign uniform, graded;
  int evaluations = 0;  ///< gain limits computed (candidates)
};

/// The uniform design: f_c on 4 log-spaced points across the band × ζ on 2 points of the goal's
/// range (its geometric thirds; assumption), the best mean. The graded design starts
/// from it and moves the spread (f_first, f_last) apart or together in log frequency, both
/// along, and ζ, keeping a move only if it lowers the mean (at most 4 rounds, the step halved
/// when no move helps), so it is never worse than the uniform design on the band. The goal
/// gives the signs, margin, ζ range and spillover limit; its fc_hz is set to √(lo hi), its
/// depth window to the band. `direction` holds the gain per cell (e.g. 1/|G_ii^qs|).
/// @throws std::invalid_argument if the band is not 0 < lo < hi or the direction is not one
///         positive entry per cell.
GradedComparison DesignGraded(const DesignEvaluator& evaluator, DesignGoal goal, double band_lo_hz,
                              double band_hi_hz, const Eigen::VectorXd& direction);

/// The corner frequencies of a graded array: n log-spaced from f_first to f_last.
std::vector<double> GradedCorners(int n, double f_first_hz, double f_last_hz);

}  // namespace metabeam::analysis
