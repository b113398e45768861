// Vector fitting at one order and the automatic choice of the order: the starting poles, the
// relocation loop with its stopping rules, the final residues and the report of the fit.

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>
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
// Automatic order: start with two pairs and grow by a pair (structural responses are pairs; a
// real pole, such as the charge amplifier's, comes from a pair that relocation splits).
constexpr int kAutoStartOrder = 4;
// The noise-level stop asks every entry to be within this factor of its own noise estimate. A
// per-entry estimate from ~10³ points scatters by several per cent and is biased up by what
// remains of the resonances, while an entry whose modes are not fitted yet is many times its
// noise (at least 9 times on tests/data/identify before the floor): the check is there to
// catch such an entry, which the weighted error of uniform weights barely sees.
constexpr double kEntryNoiseMargin = 1.5;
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

// Lagrange weights c of the cubic through x[k−2], x[k−1], x[k+1], x[k+2], evaluated at x[k];
// false if two of the nodes coincide.
bool CubicNeighbourWeights(const VectorXcd& s, Eigen::Index k, double c[4]) {
  const double x = s[k].imag();
  const double nodes[4] = {s[k - 2].imag(), s[k - 1].imag(), s[k + 1].imag(), s[k + 2].imag()};
  for (int a = 0; a < 4; ++a) {
    double w = 1.0;
    for (int b = 0; b < 4; ++b) {
      if (b == a) continue;
      const double gap = nodes[a] - nodes[b];
      if (gap == 0.0) return false;
      w *= (x - nodes[b]) / gap;
    }
    c[a] = w;
  }
  return true;
}

// The median of `v`, which it reorders.
double MedianInPlace(std::vector<double>& v) {
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// The median absolute deviation of log v over v's positive values (infinite if there are none):
// how unequal the values are, whatever their scale.
double LogSpread(const std::vector<double>& v, std::vector<double>& scratch) {
  scratch.clear();
  for (double x : v)
    if (x > 0.0) scratch.push_back(std::log(x));
  if (scratch.empty()) return std::numeric_limits<double>::infinity();
  const double center = MedianInPlace(scratch);
  for (double& x : scratch) x = std::abs(x - center);
  return MedianInPlace(scratch);
}

// A fit at the noise level: the weighted error at most the weighted noise, and no entry far
// above its own noise (all-zero entries, whose error is absolute, are left out).
bool AtNoiseLevel(const Problem& pb, const VectorFitReport& r, const NoiseEstimate& noise) {
  if (!(noise.weighted > 0.0) || r.weighted_rel_error > noise.weighted) return false;
  for (int j = 0; j < pb.m; ++j)
    for (int i = 0; i < pb.p; ++i) {
      const int e = i + pb.p * j;
      if (!(pb.H.col(e).cwiseAbs().maxCoeff() > 0.0)) continue;
      if (r.rms_rel_error(i, j) > kEntryNoiseMargin * noise.entry[e]) return false;
    }
  return true;
}

}  // namespace

NoiseEstimate EstimateNoise(const Problem& pb) {
  NoiseEstimate out;
  out.entry = VectorXd::Zero(pb.P);
  constexpr int kStencil = 2;  // neighbours on each side
  if (pb.F < 2 * kStencil + 1 || !(pb.data_norm2 > 0.0)) return out;
  // The weights depend on the grid only.
  MatrixXd c(4, pb.F);
  std::vector<char> usable(pb.F, 0);
  for (int k = kStencil; k < pb.F - kStencil; ++k)
    usable[k] = CubicNeighbourWeights(pb.s, k, &c(0, k));
  // For complex Gaussian noise |r|²/E|r|² is a unit exponential variable, whose median is ln 2.
  const double median_of_unit = std::log(2.0);
  std::vector<double> proportional, constant, scratch;
  proportional.reserve(pb.F);
  constant.reserve(pb.F);
  scratch.reserve(pb.F);
  double weighted_noise2 = 0.0;
  for (int e = 0; e < pb.P; ++e) {
    proportional.clear();
    constant.clear();
    const auto h = pb.H.col(e);
    for (int k = kStencil; k < pb.F - kStencil; ++k) {
      if (!usable[k]) continue;
      const int at[4] = {k - 2, k - 1, k + 1, k + 2};
      Complex r = h[k];
      double magnitude2 = std::norm(h[k]), gain2 = 1.0;
      for (int a = 0; a < 4; ++a) {
        r -= c(a, k) * h[at[a]];
        magnitude2 += c(a, k) * c(a, k) * std::norm(h[at[a]]);
        gain2 += c(a, k) * c(a, k);
      }
      if (!(magnitude2 > 0.0)) continue;  // a stretch of zeros holds no noise to measure
      proportional.push_back(std::norm(r) / magnitude2);
      constant.push_back(std::norm(r) / gain2);
    }
    const double data2 = h.squaredNorm();
    if (proportional.empty() || !(data2 > 0.0)) continue;
    const bool relative = LogSpread(proportional, scratch) <= LogSpread(constant, scratch);
    const double level2 = MedianInPlace(relative ? proportional : constant) / median_of_unit;
    const auto w2 = pb.W.col(e).array().square();
    const double noise2 = relative ? level2 * data2 : level2 * pb.F;
    out.entry[e] = std::sqrt(noise2 / data2);
    weighted_noise2 += relative ? level2 * (w2 * h.array().abs2()).sum() : level2 * w2.sum();
  }
  out.weighted = std::sqrt(weighted_noise2 / pb.data_norm2);
  return out;
}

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

OrderFit FitAutomaticOrder(const Problem& pb, const NoiseEstimate& noise,
                           const VectorFitOptions& options) {
  // Fresh starting poles at every order: a warm start would carry the previous order's
  // misplaced poles along.
  const int top = std::min(options.max_order, 2 * pb.F - pb.constant_columns());
  std::vector<OrderFit> fits;
  double best_weighted = std::numeric_limits<double>::infinity();
  double best_worst = std::numeric_limits<double>::infinity();
  int stalls = 0;
  OrderStop stop = OrderStop::kMaxOrder;
  const double keep = 1.0 - options.order_improvement;
  for (int N = std::min(kAutoStartOrder, top); N <= top; N += 2) {
    fits.push_back(FitOrder(pb, N, options));
    const VectorFitReport& r = fits.back().report;
    // Against the best of all lower orders, not the last one: a slow drift down past the floor
    // (more poles fitting more noise) must not count as progress step after step.
    const bool improved =
        r.weighted_rel_error < keep * best_weighted || r.worst_rms_rel_error < keep * best_worst;
    best_weighted = std::min(best_weighted, r.weighted_rel_error);
    best_worst = std::min(best_worst, r.worst_rms_rel_error);
    stalls = improved ? 0 : stalls + 1;
    if (r.worst_rms_rel_error < kExactFit) {
      stop = OrderStop::kRoundOff;
      break;
    }
    if (options.stop_at_noise && AtNoiseLevel(pb, r, noise)) {
      stop = OrderStop::kNoiseLevel;
      break;
    }
    if (stalls >= options.order_patience) {
      stop = OrderStop::kPatience;
      break;
    }
  }
  // The smallest order as good as the best: past the floor, more poles only fit the noise, and
  // each pole costs states in every later analysis.
  const double accept = 1.0 + options.order_tolerance;
  size_t chosen = fits.size() - 1;
  for (size_t n = 0; n < fits.size(); ++n) {
    const VectorFitReport& r = fits[n].report;
    if (r.weighted_rel_error <= accept * best_weighted &&
        r.worst_rms_rel_error <= accept * best_worst) {
      chosen = n;
      break;
    }
  }
  OrderFit out = std::move(fits[chosen]);
  VectorFitReport& rep = out.report;
  rep.order_stop = stop;
  rep.tried_orders.reserve(fits.size());
  rep.tried_errors.reserve(fits.size());
  rep.tried_weighted_errors.reserve(fits.size());
  for (size_t n = 0; n < fits.size(); ++n) {
    // fits[chosen] was moved from; its figures are in `rep`.
    const VectorFitReport& r = n == chosen ? rep : fits[n].report;
    rep.tried_orders.push_back(r.order);
    rep.tried_errors.push_back(r.worst_rms_rel_error);
    rep.tried_weighted_errors.push_back(r.weighted_rel_error);
  }
  return out;
}

}  // namespace metabeam::sysid::internal
