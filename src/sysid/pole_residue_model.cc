#include <Eigen/Dense>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <complex>
#include <vector>

#include "metabeam/error.h"
#include "metabeam/lti/frequency_evaluation.h"
#include "metabeam/sysid/vector_fit.h"
#include "sysid/internal/vector_fit_core.h"

// The pole-residue model's evaluation and its state-space realizations, and the choice among
// them for the plant of a fit.

namespace metabeam::sysid {

using Eigen::MatrixXcd;
using Eigen::MatrixXd;
using internal::Complex;

Eigen::MatrixXcd PoleResidueModel::Evaluate(std::complex<double> s) const {
  MatrixXcd G = D.cast<Complex>() + s * E.cast<Complex>();
  for (int r = 0; r < order(); ++r) G += residues[r] / (s - poles[r]);
  return G;
}

lti::FrequencyResponse PoleResidueModel::Evaluate(const lti::FrequencyGrid& grid) const {
  lti::FrequencyResponse G(grid, num_outputs(), num_inputs(), input_names, output_names);
  for (int k = 0; k < grid.size(); ++k) G.Matrix(k) = Evaluate(Complex(0.0, grid[k]));
  return G;
}

lti::StateSpace PoleResidueModel::ToStateSpace() const {
  const int p = num_outputs(), m = num_inputs(), N = order();
  // Column realization of G (m ≤ p) or of Gᵀ (p < m, transposed back at the end): the smaller
  // channel count sets the number of states per pole.
  const bool transpose = p < m;
  const int ins = transpose ? p : m, outs = transpose ? m : p, n = N * ins;
  MatrixXd A = MatrixXd::Zero(n, n), B = MatrixXd::Zero(n, ins), C = MatrixXd::Zero(outs, n);
  int at = 0;
  for (int r = 0; r < N; ++r) {
    const Complex a = poles[r];
    if (a.imag() < 0.0) continue;  // the conjugate of the pair realized just before
    const MatrixXcd R = transpose ? MatrixXcd(residues[r].transpose()) : residues[r];
    for (int j = 0; j < ins; ++j) {
      if (a.imag() > 0.0) {
        A(at, at) = a.real();
        A(at, at + 1) = a.imag();
        A(at + 1, at) = -a.imag();
        A(at + 1, at + 1) = a.real();
        B(at, j) = 2.0;
        C.col(at) = R.col(j).real();
        C.col(at + 1) = R.col(j).imag();
        at += 2;
      } else {
        A(at, at) = a.real();
        B(at, j) = 1.0;
        C.col(at) = R.col(j).real();
        at += 1;
      }
    }
  }
  METABEAM_DEMAND(at == n);
  if (transpose) {
    return lti::StateSpace(A.transpose(), C.transpose(), B.transpose(), D, input_names,
                           output_names);
  }
  return lti::StateSpace(A, B, C, D, input_names, output_names);
}

lti::StateSpace PoleResidueModel::ToStateSpace(double rank_tolerance) const {
  if (!(rank_tolerance > 0.0)) return ToStateSpace();
  const int p = num_outputs(), m = num_inputs(), N = order();
  // The kept components R ≈ Σ_l u_l w_lᵀ of each pole: complex for a pair, real for a real
  // pole (whose residue is real, so its SVD is taken in real arithmetic).
  struct Component {
    Complex a;
    Eigen::VectorXcd u, w;
  };
  std::vector<Component> kept;
  int n = 0;
  for (int r = 0; r < N; ++r) {
    const Complex a = poles[r];
    if (a.imag() < 0.0) continue;  // the conjugate of the pair realized just before
    const bool pair = a.imag() > 0.0;
    if (pair) {
      const Eigen::JacobiSVD<MatrixXcd> svd(residues[r], Eigen::ComputeThinU | Eigen::ComputeThinV);
      const Eigen::VectorXd& sv = svd.singularValues();
      for (Eigen::Index l = 0; l < sv.size() && sv(l) > rank_tolerance * sv(0); ++l) {
        kept.push_back({a, svd.matrixU().col(l), sv(l) * svd.matrixV().col(l).conjugate()});
        n += 2;
      }
    } else {
      const Eigen::JacobiSVD<MatrixXd> svd(residues[r].real(),
                                           Eigen::ComputeThinU | Eigen::ComputeThinV);
      const Eigen::VectorXd& sv = svd.singularValues();
      for (Eigen::Index l = 0; l < sv.size() && sv(l) > rank_tolerance * sv(0); ++l) {
        kept.push_back({a, svd.matrixU().col(l).cast<Complex>(),
                        (sv(l) * svd.matrixV().col(l)).cast<Complex>()});
        n += 1;
      }
    }
  }
  MatrixXd A = MatrixXd::Zero(n, n), B = MatrixXd::Zero(n, m), C = MatrixXd::Zero(p, n);
  int at = 0;
  for (const Component& c : kept) {
    if (c.a.imag() > 0.0) {
      A(at, at) = c.a.real();
      A(at, at + 1) = -c.a.imag();
      A(at + 1, at) = c.a.imag();
      A(at + 1, at + 1) = c.a.real();
      B.row(at) = c.w.real().transpose();
      B.row(at + 1) = c.w.imag().transpose();
      C.col(at) = 2.0 * c.u.real();
      C.col(at + 1) = -2.0 * c.u.imag();
      at += 2;
    } else {
      A(at, at) = c.a.real();
      B.row(at) = c.w.real().transpose();
      C.col(at) = c.u.real();
      at += 1;
    }
  }
  METABEAM_DEMAND(at == n);
  return lti::StateSpace(A, B, C, D, input_names, output_names);
}

namespace internal {
namespace {

// Worst per-entry RMS relative difference ‖a_ij − b_ij‖₂/‖b_ij‖₂ (absolute for an all-zero
// entry of b), as VectorFitReport::rms_rel_error.
double WorstRelativeDifference(const lti::FrequencyResponse& a, const lti::FrequencyResponse& b) {
  double worst = 0.0;
  for (int i = 0; i < b.num_outputs(); ++i)
    for (int j = 0; j < b.num_inputs(); ++j) {
      double ref = 0.0, diff = 0.0;
      for (int k = 0; k < b.num_frequencies(); ++k) {
        ref += std::norm(b(k, i, j));
        diff += std::norm(a(k, i, j) - b(k, i, j));
      }
      worst = std::max(worst, ref > 0.0 ? std::sqrt(diff / ref) : std::sqrt(diff));
    }
  return worst;
}

lti::FrequencyResponse Response(const lti::StateSpace& ss, const lti::FrequencyGrid& grid) {
  return lti::EvaluateFrequencyResponse(ss, grid, lti::EvaluationMethod::kEigen);
}

}  // namespace

// The realization of the plant: the largest rank tolerance (decades 1e-1 … 1e-12) whose
// response differs from the full realization's by at most growth × the fit's worst error in
// every entry (RMS over the grid), else the full one. The criterion is against the full model,
// not the data: with noisy data a truncation can lower the error to the data while still
// moving the small cross-couplings a closed loop depends on.
lti::StateSpace ChooseRealization(const PoleResidueModel& model, const lti::FrequencyResponse& G,
                                  double growth, VectorFitReport& report) {
  lti::StateSpace full = model.ToStateSpace();
  const lti::FrequencyResponse full_response = Response(full, G.grid());
  report.rank_tolerance = 0.0;
  report.realized_states = full.num_states();
  report.realized_worst_rms_rel_error = WorstRelativeDifference(full_response, G);
  if (!(growth > 0.0)) return full;
  // A fit to round-off still allows a change at round-off.
  const double allowed = growth * std::max(report.worst_rms_rel_error, 1e-12);
  for (int e = 1; e <= 12; ++e) {
    const double tol = std::pow(10.0, -e);
    lti::StateSpace reduced = model.ToStateSpace(tol);
    if (reduced.num_states() >= full.num_states()) break;  // no smaller tolerance helps either
    const lti::FrequencyResponse response = Response(reduced, G.grid());
    if (WorstRelativeDifference(response, full_response) <= allowed) {
      report.rank_tolerance = tol;
      report.realized_states = reduced.num_states();
      report.realized_worst_rms_rel_error = WorstRelativeDifference(response, G);
      return reduced;
    }
  }
  return full;
}

}  // namespace internal
}  // namespace metabeam::sysid
