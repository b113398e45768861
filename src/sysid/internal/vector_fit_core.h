#pragma once
// The pieces of the vector fit (sysid/vector_fit.h) that its source files share: the problem in
// normalized frequency, one pole relocation, the residue solve, the fit at one order or at the
// automatic order, and the choice of the plant's realization.

#include <Eigen/Dense>
#include <complex>
#include <string>
#include <vector>

#include "metabeam/lti/frequency_grid.h"
#include "metabeam/lti/frequency_response.h"
#include "metabeam/lti/state_space.h"
#include "metabeam/sysid/vector_fit.h"

namespace metabeam::sysid::internal {

using Complex = std::complex<double>;
using Eigen::MatrixXcd;
using Eigen::MatrixXd;
using Eigen::VectorXcd;
using Eigen::VectorXd;

// A pole in normalized frequency: a real pole (Im a = 0) or the upper member of a complex pair
// (Im a > 0, conj a implied). A list is kept sorted by |a|.
using PoleList = std::vector<Complex>;

// The number of poles of a list, a pair counting 2.
int PoleCount(const PoleList& poles);
// Sorts by |a|, then by Im a.
void SortPoles(PoleList& poles);

// The data of one fit in normalized frequency s̄ = s/ω0.
struct Problem {
  int F = 0, p = 0, m = 0, P = 0;
  double omega0 = 1.0;
  VectorXcd s;  // jω_k/ω0
  MatrixXcd H;  // F × P, column e = i + p·j
  MatrixXd W;   // F × P weights
  bool common_weights = true;
  bool fit_d = true, fit_e = false, symmetric = false;
  double data_norm2 = 0.0;  // Σ_e Σ_k w² |h|²
  std::vector<std::string> input_names, output_names;
  lti::FrequencyGrid grid;

  int constant_columns() const { return (fit_d ? 1 : 0) + (fit_e ? 1 : 0); }
};

// The data of `G` in normalized frequency with the weights of `options`.
// @throws std::invalid_argument as VectorFit for invalid options or data.
Problem MakeProblem(const lti::FrequencyResponse& G, const VectorFitOptions& options);

// One relocation: the zeros of σ for the current poles, and the weighted error of the current
// poles (their residues fitted by least squares), which the same QR gives for free.
struct Relocation {
  PoleList poles;
  double weighted_error2 = 0.0;  // Σ_e ‖w (h − Φ0 x_e)‖²
  int flipped = 0;
  bool finite = true;
};

Relocation Relocate(const Problem& pb, const PoleList& poles);

// max over the new poles of the relative distance to the nearest old pole.
double PoleChange(const PoleList& before, const PoleList& after);

// Residues of fixed poles: x_e (n0 real unknowns, normalized units) per entry, by weighted
// linear least squares; shared entries of a symmetric fit get one solution.
struct ResidueFit {
  MatrixXd X;  // n0 × P
  MatrixXcd basis;
  bool rank_deficient = false;
};

ResidueFit SolveResidues(const Problem& pb, const PoleList& poles, bool symmetric);

// A fit at one order.
struct OrderFit {
  PoleResidueModel model;
  VectorFitReport report;
};

// Relaxed pole relocation from fresh starting poles at order N, then the final residues.
OrderFit FitOrder(const Problem& pb, int N, const VectorFitOptions& options);

// The noise of the data (VectorFitReport::noise_level): per entry, ν̂_e, the relative RMS noise
// (0 for an all-zero entry, and for every entry when the grid has fewer than 5 frequencies),
// and the level weighted as the fit weighs the entries.
struct NoiseEstimate {
  VectorXd entry;  // P
  double weighted = 0.0;
};

NoiseEstimate EstimateNoise(const Problem& pb);

// The automatic order search of VectorFitOptions (order 0), with tried_orders, tried_errors,
// tried_weighted_errors and order_stop filled in.
OrderFit FitAutomaticOrder(const Problem& pb, const NoiseEstimate& noise,
                           const VectorFitOptions& options);

// The realization of the plant for VectorFitOptions::realization_growth; fills the report's
// realized_states, rank_tolerance and realized_worst_rms_rel_error.
lti::StateSpace ChooseRealization(const PoleResidueModel& model, const lti::FrequencyResponse& G,
                                  double growth, VectorFitReport& report);

}  // namespace metabeam::sysid::internal
