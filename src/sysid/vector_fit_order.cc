// Vector fitting at one order and the automatic choice of the order: the starting poles, the
// relocation loop with its stopping rules, the final residues and the report of the fit.

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

#include "sysid/internal/vector_fit_core.h"

namespace metabeam::sysid::internal {
namespace {

// Starting poles −α ± jβ with α = 0.01 β (Gustavsen & Semlyen 1999).
constexpr double kStartDamping = 0.01;
// kInverseMagnitude floors |G| at this fraction of the entry's largest |G| (finite weights at
// exact zeros of the data).
constexpr double kMagnitudeFloor = 1e-12;
// Automatic order: start with two pairs, grow by a pair, accept an order that lowers the worst
// RMS relative error by more than 10 %, stop after two misses in a row or below round-off.
constexpr int kAutoStartOrder = 4;
constexpr double kAutoImprovement = 0.10;
constexpr int kAutoPatience = 2;
// A weighted relative error below this is a fit to round-off (double precision data carry
// ~1e-16; the seed twin's exact data fit to ~1e-13): relocation stops, automatic order stops.
constexpr double kExactFit = 1e-10;

// The model in rad/s from the normalized poles and coefficients: c/(s̄ − ā) = ω0 c/(s − a), so
// residues scale by ω0, poles by ω0, and ē s̄ = (ē/ω0) s.
PoleResidueModel BuildModel(const Problem& pb, const PoleList& poles, const MatrixXd& X) {
  PoleResidueModel model;
  const int N = PoleCount(poles);
  model.poles.resize(N);
  model.residues.reserve(N);
  model.input_names = pb.input_names;
  model.output_names = pb.output_names;
  auto residue = [&](int col, bool pair) {
    MatrixXcd R(pb.p, pb.m);
    for (int j = 0; j < pb.m; ++j)
      for (int i = 0; i < pb.p; ++i) {
        const int e = i + pb.p * j;
        R(i, j) = pb.omega0 * Complex(X(col, e), pair ? X(col + 1, e) : 0.0);
      }
    return R;
  };
  int col = 0, at = 0;
  for (const Complex& a : poles) {
    if (a.imag() > 0.0) {
      const MatrixXcd R = residue(col, true);
      model.poles[at++] = pb.omega0 * a;
      model.poles[at++] = pb.omega0 * std::conj(a);
      model.residues.push_back(R);
      model.residues.push_back(R.conjugate());
      col += 2;
    } else {
      model.poles[at++] = pb.omega0 * a;
      model.residues.push_back(residue(col, false));
      col += 1;
    }
  }
  model.D = MatrixXd::Zero(pb.p, pb.m);
  model.E = MatrixXd::Zero(pb.p, pb.m);
  for (int j = 0; j < pb.m; ++j)
    for (int i = 0; i < pb.p; ++i) {
      const int e = i + pb.p * j;
      int c = N;
      if (pb.fit_d) model.D(i, j) = X(c++, e);
      if (pb.fit_e) model.E(i, j) = X(c++, e) / pb.omega0;
    }
  return model;
}

// Log spacing because structural modes spread over decades; the light damping keeps every
// starting pole close to the axis, where each one sees the data near its frequency.
PoleList StartingPoles(const Problem& pb, int N) {
  const VectorXd& omega = pb.grid.omega();
  double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  for (Eigen::Index k = 0; k < omega.size(); ++k) {
    if (omega[k] > 0.0) lo = std::min(lo, omega[k] / pb.omega0);
    hi = std::max(hi, omega[k] / pb.omega0);
  }
  PoleList poles;
  const int pairs = N / 2;
  for (int k = 0; k < pairs; ++k) {
    const double t = pairs > 1 ? static_cast<double>(k) / (pairs - 1) : 0.5;
    const double beta = lo * std::pow(hi / lo, t);
    poles.emplace_back(-kStartDamping * beta, beta);
  }
  if (N % 2 == 1) poles.emplace_back(-std::sqrt(lo * hi), 0.0);
  SortPoles(poles);
  return poles;
}

}  // namespace

OrderFit FitOrder(const Problem& pb, int N, const VectorFitOptions& options) {
  PoleList poles = StartingPoles(pb, N);
  PoleList best_poles = poles;
  double best_error2 = std::numeric_limits<double>::infinity(), previous_error2 = 0.0;
  int flipped = 0, best_flipped = 0, iterations = 0;
  bool converged = false, failed = false;
  for (int it = 0; it < options.iterations; ++it) {
    const Relocation step = Relocate(pb, poles);
    if (!step.finite) {
      failed = true;
      break;
    }
    iterations = it + 1;
    // step.weighted_error2 belongs to `poles`, the poles the step started from.
    if (step.weighted_error2 < best_error2) {
      best_error2 = step.weighted_error2;
      best_poles = poles;
      best_flipped = flipped;
    }
    if (step.weighted_error2 <= kExactFit * kExactFit * pb.data_norm2) {
      // The poles reproduce the data to round-off; the remaining poles are undetermined and
      // would only wander.
      converged = true;
      break;
    }
    const double change = PoleChange(poles, step.poles);
    const bool error_settled =
        it > 0 && std::abs(std::sqrt(step.weighted_error2) - std::sqrt(previous_error2)) <=
                      options.tolerance * std::sqrt(previous_error2);
    previous_error2 = step.weighted_error2;
    poles = step.poles;
    flipped = step.flipped;
    if (change < options.tolerance || error_settled) {
      converged = true;
      break;
    }
  }

  // The last poles or the best seen, judged by the error the relocation measures (per entry,
  // without the symmetry constraint), so that the two are compared alike.
  auto error_of = [&](const ResidueFit& f) {
    return (pb.W.array() * (f.basis * f.X.cast<Complex>() - pb.H).array().abs()).square().sum();
  };
  ResidueFit fit = SolveResidues(pb, poles, false);
  double error2 = error_of(fit);
  if (!fit.X.allFinite() || best_error2 < error2) {
    // The relocation wandered (noisy data, spurious poles): keep the best poles seen.
    poles = best_poles;
    flipped = best_flipped;
    fit = SolveResidues(pb, poles, false);
    error2 = error_of(fit);
  }
  if (pb.symmetric) {
    fit = SolveResidues(pb, poles, true);
    error2 = error_of(fit);
  }
  MatrixXcd fitted = fit.basis * fit.X.cast<Complex>();
  if (!fit.X.allFinite()) {
    // Nothing finite to offer but the constant term: zero residues keep the model finite.
    fit.X.setZero();
    fitted.setZero();
    error2 = pb.data_norm2;
    failed = true;
  }

  OrderFit out;
  out.model = BuildModel(pb, poles, fit.X);
  VectorFitReport& r = out.report;
  r.order = N;
  r.iterations = iterations;
  r.flipped_poles = flipped;
  r.status = failed || fit.rank_deficient ? FitStatus::kIllConditioned
             : converged                  ? FitStatus::kConverged
                                          : FitStatus::kMaxIterations;
  r.poles = out.model.poles;
  r.pole_frequency_hz = r.poles.cwiseAbs() / lti::kTwoPi;
  r.pole_damping.resize(N);
  for (int k = 0; k < N; ++k) r.pole_damping[k] = -r.poles[k].real() / std::abs(r.poles[k]);
  r.rms_rel_error.resize(pb.p, pb.m);
  for (int j = 0; j < pb.m; ++j)
    for (int i = 0; i < pb.p; ++i) {
      const int e = i + pb.p * j;
      const double data = pb.H.col(e).norm(), diff = (fitted.col(e) - pb.H.col(e)).norm();
      r.rms_rel_error(i, j) = data > 0.0 ? diff / data : diff;
    }
  r.worst_rms_rel_error = r.rms_rel_error.maxCoeff();
  r.weighted_rel_error = pb.data_norm2 > 0.0 ? std::sqrt(error2 / pb.data_norm2) : 0.0;
  return out;
}

Problem MakeProblem(const lti::FrequencyResponse& G, const VectorFitOptions& options) {
  Problem pb;
  pb.F = G.num_frequencies();
  pb.p = G.num_outputs();
  pb.m = G.num_inputs();
  pb.P = pb.p * pb.m;
  if (pb.P == 0) {
    throw std::invalid_argument(fmt::format(
        "VectorFit(): the response has no entries ({} outputs × {} inputs).", pb.p, pb.m));
  }
  options.Validate(pb.F, pb.p, pb.m);
  const VectorXd& omega = G.grid().omega();
  int positive = 0;
  for (Eigen::Index k = 0; k < omega.size(); ++k) positive += omega[k] > 0.0 ? 1 : 0;
  if (positive < 2) {
    throw std::invalid_argument(
        fmt::format("VectorFit(): the grid needs at least 2 frequencies > 0; got {}.", positive));
  }
  pb.grid = G.grid();
  pb.omega0 = omega.maxCoeff();
  pb.s = VectorXcd(pb.F);
  for (int k = 0; k < pb.F; ++k) pb.s[k] = Complex(0.0, omega[k] / pb.omega0);
  pb.H.resize(pb.F, pb.P);
  for (int k = 0; k < pb.F; ++k)
    for (int j = 0; j < pb.m; ++j)
      for (int i = 0; i < pb.p; ++i) {
        const Complex v = G(k, i, j);
        if (!std::isfinite(v.real()) || !std::isfinite(v.imag())) {
          throw std::invalid_argument(
              fmt::format("VectorFit(): G({}, {}) at ω = {} rad/s (frequency {}) is not finite.", i,
                          j, omega[k], k));
        }
        pb.H(k, i + pb.p * j) = v;
      }
  switch (options.weight) {
    case FitWeight::kUniform:
      pb.W = MatrixXd::Ones(pb.F, pb.P);
      break;
    case FitWeight::kInverseMagnitude:
      pb.W.resize(pb.F, pb.P);
      for (int e = 0; e < pb.P; ++e) {
        const VectorXd mag = pb.H.col(e).cwiseAbs();
        if (!(mag.maxCoeff() > 0.0)) {
          pb.W.col(e).setOnes();  // an all-zero entry has no scale to be relative to
          continue;
        }
        pb.W.col(e) = mag.cwiseMax(kMagnitudeFloor * mag.maxCoeff()).cwiseInverse();
      }
      break;
    case FitWeight::kUser:
      pb.W = options.user_weights;
      break;
  }
  pb.common_weights = true;
  for (int e = 1; e < pb.P && pb.common_weights; ++e)
    pb.common_weights = pb.W.col(e) == pb.W.col(0);
  pb.fit_d = options.fit_d;
  pb.fit_e = options.fit_e;
  pb.symmetric = options.symmetric;
  pb.data_norm2 = (pb.W.array() * pb.H.array().abs()).square().sum();
  pb.input_names = G.input_names();
  pb.output_names = G.output_names();
  return pb;
}

OrderFit FitAutomaticOrder(const Problem& pb, const VectorFitOptions& options) {
  const int extra = pb.constant_columns();
  OrderFit chosen;
  // Fresh starting poles at every order: a warm start would carry the previous order's
  // misplaced poles along.
  const int top = std::min(options.max_order, 2 * pb.F - extra);
  std::vector<int> tried;
  std::vector<double> errors;
  double accepted_error = std::numeric_limits<double>::infinity();
  int misses = 0;
  for (int N = std::min(kAutoStartOrder, top); N <= top; N += 2) {
    OrderFit fit = FitOrder(pb, N, options);
    tried.push_back(N);
    errors.push_back(fit.report.worst_rms_rel_error);
    if (tried.size() == 1 ||
        fit.report.worst_rms_rel_error < (1.0 - kAutoImprovement) * accepted_error) {
      accepted_error = fit.report.worst_rms_rel_error;
      chosen = std::move(fit);
      misses = 0;
    } else {
      ++misses;
    }
    if (accepted_error < kExactFit || misses >= kAutoPatience) break;
  }
  chosen.report.tried_orders = std::move(tried);
  chosen.report.tried_errors = std::move(errors);
  return chosen;
}

}  // namespace metabeam::sysid::internal
