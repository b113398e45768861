#include "metabeam/sysid/vector_fit.h"

#include <fmt/format.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <stdexcept>

#include "metabeam/error.h"
#include "metabeam/lti/frequency_evaluation.h"

namespace metabeam::sysid {
namespace {

using Complex = std::complex<double>;
using Eigen::MatrixXcd;
using Eigen::MatrixXd;
using Eigen::VectorXcd;
using Eigen::VectorXd;

// Starting poles −α ± jβ with α = 0.01 β (Gustavsen & Semlyen 1999).
constexpr double kStartDamping = 0.01;
// Below this |d̃| the relaxed solution is close to the trivial σ = 0 and the zeros of σ are
// meaningless; the step is re-solved with d̃ fixed to 1, the classical non-relaxed form.
constexpr double kRelaxedFloor = 1e-8;
// A relocated pole on the imaginary axis is moved this far (relative to max(|a|, ω_max)) into
// the left half plane, so that the basis stays finite on the grid.
constexpr double kAxisOffset = 1e-9;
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
// Relative rank threshold of the residue least squares (columns equilibrated): below it a
// column is numerically a combination of the others, e.g. two merged poles.
constexpr double kRankThreshold = 1e-13;
// Entries are split over OpenMP threads only when a step's flop count (about 6 · P · 2F · n²)
// exceeds this: below it, waking the threads costs more than they save.
constexpr double kParallelFlops = 2e7;

// A pole in normalized frequency: a real pole (Im a = 0) or the upper member of a complex pair
// (Im a > 0, conj a implied). A list is kept sorted by |a|.
using PoleList = std::vector<Complex>;

int PoleCount(const PoleList& poles) {
  int n = 0;
  for (const Complex& a : poles) n += a.imag() > 0.0 ? 2 : 1;
  return n;
}

void SortPoles(PoleList& poles) {
  std::sort(poles.begin(), poles.end(), [](const Complex& x, const Complex& y) {
    if (std::abs(x) != std::abs(y)) return std::abs(x) < std::abs(y);
    return x.imag() < y.imag();
  });
}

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

// Φ(k, col): the real basis of the poles at s̄_k. A real pole a gives 1/(s − a); a pair gives
// 1/(s − a) + 1/(s − ā) and j/(s − a) − j/(s − ā), whose real coefficients (c', c'') are the
// residue c' + jc'' at a and its conjugate at ā.
void FillBasis(const PoleList& poles, const VectorXcd& s, MatrixXcd* phi) {
  phi->resize(s.size(), PoleCount(poles));
  const Complex j(0.0, 1.0);
  for (Eigen::Index k = 0; k < s.size(); ++k) {
    int col = 0;
    for (const Complex& a : poles) {
      const Complex t1 = 1.0 / (s[k] - a);
      if (a.imag() > 0.0) {
        const Complex t2 = 1.0 / (s[k] - std::conj(a));
        (*phi)(k, col++) = t1 + t2;
        (*phi)(k, col++) = j * (t1 - t2);
      } else {
        (*phi)(k, col++) = t1;
      }
    }
  }
}

// The complex model basis [Φ, 1 (fit_d), s (fit_e)], F × n0.
MatrixXcd ModelBasis(const Problem& pb, const MatrixXcd& phi) {
  const Eigen::Index N = phi.cols();
  MatrixXcd basis(pb.F, N + pb.constant_columns());
  basis.leftCols(N) = phi;
  Eigen::Index col = N;
  if (pb.fit_d) basis.col(col++).setOnes();
  if (pb.fit_e) basis.col(col++) = pb.s;
  return basis;
}

// Real and imaginary parts stacked, each row k scaled by w_k: the 2F × n real form of
// Σ_k w_k² |basis_k x − ...|².
void Realify(const MatrixXcd& basis, const Eigen::Ref<const VectorXd>& w,
             Eigen::Ref<MatrixXd> out) {
  const Eigen::Index F = basis.rows();
  out.topRows(F) = w.asDiagonal() * basis.real();
  out.bottomRows(F) = w.asDiagonal() * basis.imag();
}

// The σ columns of entry h and its data column: [−w h Φ, −w h, w h] in real form, 2F × (N + 2).
void FillSigmaColumns(const MatrixXcd& phi, const Eigen::Ref<const VectorXcd>& h,
                      const Eigen::Ref<const VectorXd>& w, Eigen::Ref<MatrixXd> out) {
  const Eigen::Index F = phi.rows(), N = phi.cols();
  for (Eigen::Index c = 0; c < N; ++c) {
    for (Eigen::Index k = 0; k < F; ++k) {
      const Complex v = -w[k] * h[k] * phi(k, c);
      out(k, c) = v.real();
      out(F + k, c) = v.imag();
    }
  }
  for (Eigen::Index k = 0; k < F; ++k) {
    out(k, N) = -w[k] * h[k].real();
    out(F + k, N) = -w[k] * h[k].imag();
    out(k, N + 1) = w[k] * h[k].real();
    out(F + k, N + 1) = w[k] * h[k].imag();
  }
}

// One relocation: the zeros of σ for the current poles, and the weighted error of the current
// poles (their residues fitted by least squares), which the same QR gives for free.
struct Relocation {
  PoleList poles;
  double weighted_error2 = 0.0;  // Σ_e ‖w (h − Φ0 x_e)‖²
  int flipped = 0;
  bool finite = true;
};

Relocation Relocate(const Problem& pb, const PoleList& poles) {
  MatrixXcd phi;
  FillBasis(poles, pb.s, &phi);
  const int N = static_cast<int>(phi.cols());
  const MatrixXcd basis = ModelBasis(pb, phi);
  const int n0 = static_cast<int>(basis.cols()), n1 = N + 1, rows = 2 * pb.F;

  // The shared factor: with one weight profile for all entries, Q0 spans w Φ0 for every entry.
  MatrixXd Q0;
  if (pb.common_weights) {
    MatrixXd phi0(rows, n0);
    Realify(basis, pb.W.col(0), phi0);
    Eigen::HouseholderQR<MatrixXd> qr(phi0);
    Q0 = qr.householderQ() * MatrixXd::Identity(rows, n0);
  }

  // Rows e·n1 … e·n1 + n1 − 1 hold entry e's R22; the last row the relaxation.
  MatrixXd S = MatrixXd::Zero(static_cast<Eigen::Index>(pb.P) * n1 + 1, n1);
  VectorXd error2(pb.P);
  const bool parallel = 12.0 * pb.P * pb.F * n1 * static_cast<double>(n0 + n1) > kParallelFlops;
#pragma omp parallel if (parallel)
  {
    MatrixXd A, T;
    if (pb.common_weights) {
      A.resize(rows, n1 + 1);
      T.resize(n0, n1 + 1);
    } else {
      A.resize(rows, n0 + n1 + 1);
    }
#pragma omp for schedule(dynamic)
    for (int e = 0; e < pb.P; ++e) {
      if (pb.common_weights) {
        FillSigmaColumns(phi, pb.H.col(e), pb.W.col(e), A);
        // Project the σ and data columns out of span(w Φ0): what is left is exactly the part
        // the entry's own unknowns cannot absorb (the R22 block of the paper's QR).
        T.noalias() = Q0.transpose() * A;
        A.noalias() -= Q0 * T;
        error2[e] = A.col(n1).squaredNorm();
        Eigen::Ref<MatrixXd> sigma = A.leftCols(n1);
        Eigen::HouseholderQR<Eigen::Ref<MatrixXd>> qr(sigma);
        S.block(static_cast<Eigen::Index>(e) * n1, 0, n1, n1) =
            qr.matrixQR().topRows(n1).triangularView<Eigen::Upper>();
      } else {
        Realify(basis, pb.W.col(e), A.leftCols(n0));
        FillSigmaColumns(phi, pb.H.col(e), pb.W.col(e), A.rightCols(n1 + 1));
        Eigen::Ref<MatrixXd> whole = A;
        Eigen::HouseholderQR<Eigen::Ref<MatrixXd>> qr(whole);
        const auto& R = qr.matrixQR();
        S.block(static_cast<Eigen::Index>(e) * n1, 0, n1, n1) =
            R.block(n0, n0, n1, n1).triangularView<Eigen::Upper>();
        error2[e] = R.col(n0 + n1).segment(n0, n1 + 1).squaredNorm();
      }
    }
  }

  Relocation out;
  out.weighted_error2 = error2.sum();
  // Relaxation Re Σ_k σ(s_k) = F, scaled to the size of the weighted data (Gustavsen 2006).
  const double scale = std::sqrt(pb.data_norm2) / pb.F;
  const Eigen::Index last = S.rows() - 1;
  for (int c = 0; c < N; ++c) S(last, c) = scale * phi.col(c).real().sum();
  S(last, N) = scale * pb.F;
  VectorXd rhs = VectorXd::Zero(S.rows());
  rhs[last] = scale * pb.F;

  // Equilibrated columns: the σ unknowns of lightly damped and of far poles differ by orders.
  VectorXd norms = S.colwise().norm().transpose();
  for (Eigen::Index c = 0; c < norms.size(); ++c)
    if (!(norms[c] > 0.0)) norms[c] = 1.0;
  MatrixXd Ss = S * norms.cwiseInverse().asDiagonal();
  VectorXd x = Ss.colPivHouseholderQr().solve(rhs).cwiseQuotient(norms);
  double d_tilde = x[N];
  VectorXd c_tilde = x.head(N);
  if (!(std::abs(d_tilde) > kRelaxedFloor)) {
    // Non-relaxed fallback: d̃ = 1 and no constraint row.
    const MatrixXd Sn = Ss.topRows(last).leftCols(N);
    const VectorXd b = -S.topRows(last).col(N);
    c_tilde = Sn.colPivHouseholderQr().solve(b).cwiseQuotient(norms.head(N));
    d_tilde = 1.0;
  }
  if (!c_tilde.allFinite() || !std::isfinite(d_tilde)) {
    out.finite = false;
    return out;
  }

  // σ's zeros: the eigenvalues of A − b c̃ᵀ/d̃ in the real form of the header's realization.
  MatrixXd Z = MatrixXd::Zero(N, N);
  VectorXd bvec = VectorXd::Zero(N);
  int col = 0;
  for (const Complex& a : poles) {
    if (a.imag() > 0.0) {
      Z(col, col) = a.real();
      Z(col, col + 1) = a.imag();
      Z(col + 1, col) = -a.imag();
      Z(col + 1, col + 1) = a.real();
      bvec[col] = 2.0;
      col += 2;
    } else {
      Z(col, col) = a.real();
      bvec[col] = 1.0;
      col += 1;
    }
  }
  Z.noalias() -= bvec * (c_tilde.transpose() / d_tilde);
  Eigen::EigenSolver<MatrixXd> eig(Z, false);
  if (eig.info() != Eigen::Success || !eig.eigenvalues().allFinite()) {
    out.finite = false;
    return out;
  }
  for (Eigen::Index k = 0; k < eig.eigenvalues().size(); ++k) {
    Complex a = eig.eigenvalues()[k];
    if (a.imag() < 0.0) continue;  // the conjugate of a listed pair
    const int count = a.imag() > 0.0 ? 2 : 1;
    if (a.real() > 0.0) {
      a = Complex(-a.real(), a.imag());
      out.flipped += count;
    }
    if (a.real() == 0.0) a = Complex(-kAxisOffset * std::max(std::abs(a), 1.0), a.imag());
    out.poles.push_back(a);
  }
  SortPoles(out.poles);
  METABEAM_DEMAND(PoleCount(out.poles) == N);
  return out;
}

// max over the new poles of the relative distance to the nearest old pole.
double PoleChange(const PoleList& before, const PoleList& after) {
  double change = 0.0;
  for (const Complex& a : after) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const Complex& b : before)
      nearest = std::min(nearest, std::abs(a - b) / std::max(std::abs(b), 1e-300));
    change = std::max(change, nearest);
  }
  return change;
}

// The entries sharing one set of unknowns: (i, j) alone, or (i, j) and (j, i) if symmetric.
std::vector<std::vector<int>> EntryGroups(const Problem& pb, bool symmetric) {
  std::vector<std::vector<int>> groups;
  for (int j = 0; j < pb.m; ++j) {
    for (int i = 0; i < pb.p; ++i) {
      if (symmetric && i < j) continue;
      if (symmetric && i != j) {
        groups.push_back({i + pb.p * j, j + pb.p * i});
      } else {
        groups.push_back({i + pb.p * j});
      }
    }
  }
  return groups;
}

// Residues of fixed poles: x_e (n0 real unknowns, normalized units) per entry, by weighted
// linear least squares; shared entries of a symmetric fit get one solution.
struct ResidueFit {
  MatrixXd X;  // n0 × P
  MatrixXcd basis;
  bool rank_deficient = false;
};

ResidueFit SolveResidues(const Problem& pb, const PoleList& poles, bool symmetric) {
  MatrixXcd phi;
  FillBasis(poles, pb.s, &phi);
  ResidueFit out;
  out.basis = ModelBasis(pb, phi);
  const int n0 = static_cast<int>(out.basis.cols()), rows = 2 * pb.F;
  out.X.resize(n0, pb.P);
  const std::vector<std::vector<int>> groups = EntryGroups(pb, symmetric);
  const int G = static_cast<int>(groups.size());

  if (pb.common_weights) {
    MatrixXd A(rows, n0);
    Realify(out.basis, pb.W.col(0), A);
    VectorXd norms = A.colwise().norm().transpose();
    for (Eigen::Index c = 0; c < norms.size(); ++c)
      if (!(norms[c] > 0.0)) norms[c] = 1.0;
    A = A * norms.cwiseInverse().asDiagonal();
    Eigen::ColPivHouseholderQR<MatrixXd> qr(A);
    qr.setThreshold(kRankThreshold);
    out.rank_deficient = qr.rank() < n0;
    // With equal weights, the least squares of a group is that of its members' mean.
    MatrixXd B(rows, G);
    for (int g = 0; g < G; ++g) {
      VectorXcd h = VectorXcd::Zero(pb.F);
      for (int e : groups[g]) h += pb.H.col(e);
      h /= static_cast<double>(groups[g].size());
      B.col(g).head(pb.F) = pb.W.col(0).cwiseProduct(h.real());
      B.col(g).tail(pb.F) = pb.W.col(0).cwiseProduct(h.imag());
    }
    const MatrixXd sol = norms.cwiseInverse().asDiagonal() * qr.solve(B);
    for (int g = 0; g < G; ++g)
      for (int e : groups[g]) out.X.col(e) = sol.col(g);
    return out;
  }

  int deficient = 0;
  const bool parallel = 8.0 * G * rows * n0 * static_cast<double>(n0) > kParallelFlops;
#pragma omp parallel for schedule(dynamic) reduction(+ : deficient) if (parallel)
  for (int g = 0; g < G; ++g) {
    const int members = static_cast<int>(groups[g].size());
    MatrixXd A(rows * members, n0);
    VectorXd b(rows * members);
    for (int k = 0; k < members; ++k) {
      const int e = groups[g][k];
      Realify(out.basis, pb.W.col(e), A.middleRows(k * rows, rows));
      b.segment(k * rows, pb.F) = pb.W.col(e).cwiseProduct(pb.H.col(e).real());
      b.segment(k * rows + pb.F, pb.F) = pb.W.col(e).cwiseProduct(pb.H.col(e).imag());
    }
    VectorXd norms = A.colwise().norm().transpose();
    for (Eigen::Index c = 0; c < norms.size(); ++c)
      if (!(norms[c] > 0.0)) norms[c] = 1.0;
    A = A * norms.cwiseInverse().asDiagonal();
    Eigen::ColPivHouseholderQR<MatrixXd> qr(A);
    qr.setThreshold(kRankThreshold);
    if (qr.rank() < n0) ++deficient;
    const VectorXd x = qr.solve(b).cwiseQuotient(norms);
    for (int e : groups[g]) out.X.col(e) = x;
  }
  out.rank_deficient = deficient > 0;
  return out;
}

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

// A fit at one order.
struct OrderFit {
  PoleResidueModel model;
  VectorFitReport report;
};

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

// Square fits are loops (actuators = inputs, sensors = outputs); otherwise the leading
// min(p, m) channels pair up, because a Plant needs at least one cell.
lti::Plant MakePlant(const PoleResidueModel& model, lti::StateSpace realization) {
  const int p = model.num_outputs(), m = model.num_inputs(), k = std::min(p, m);
  lti::ChannelRoles roles;
  for (int i = 0; i < k; ++i) {
    roles.actuators.push_back(i);
    roles.sensors.push_back(i);
  }
  for (int j = k; j < m; ++j) roles.disturbances.push_back(j);
  for (int i = k; i < p; ++i) roles.performance.push_back(i);
  return lti::Plant(std::move(realization), roles);
}

std::string Message(const VectorFitReport& r, bool automatic, bool has_e) {
  std::string text = fmt::format(
      "{} after {} iteration(s); order {}{}; worst RMS relative error {:.3g}, weighted {:.3g}",
      ToString(r.status), r.iterations, r.order, automatic ? " (automatic)" : "",
      r.worst_rms_rel_error, r.weighted_rel_error);
  if (r.flipped_poles > 0) text += fmt::format("; {} unstable pole(s) flipped", r.flipped_poles);
  if (has_e) text += "; the plant leaves out the fitted s E term";
  return text + ".";
}

}  // namespace

const char* ToString(FitWeight weight) {
  switch (weight) {
    case FitWeight::kUniform:
      return "uniform";
    case FitWeight::kInverseMagnitude:
      return "inverse_magnitude";
    case FitWeight::kUser:
      return "user";
  }
  return "?";
}

FitWeight FitWeightFromString(const std::string& name) {
  for (FitWeight w : {FitWeight::kUniform, FitWeight::kInverseMagnitude, FitWeight::kUser})
    if (name == ToString(w)) return w;
  throw std::invalid_argument(fmt::format(
      "FitWeightFromString(): unknown weight \"{}\"; expected uniform, inverse_magnitude or "
      "user.",
      name));
}

const char* ToString(FitStatus status) {
  switch (status) {
    case FitStatus::kConverged:
      return "converged";
    case FitStatus::kMaxIterations:
      return "max_iterations";
    case FitStatus::kIllConditioned:
      return "ill_conditioned";
  }
  return "?";
}

FitStatus FitStatusFromString(const std::string& name) {
  for (FitStatus s : {FitStatus::kConverged, FitStatus::kMaxIterations, FitStatus::kIllConditioned})
    if (name == ToString(s)) return s;
  throw std::invalid_argument(fmt::format(
      "FitStatusFromString(): unknown status \"{}\"; expected converged, max_iterations or "
      "ill_conditioned.",
      name));
}

void VectorFitOptions::Validate(int num_frequencies, int num_outputs, int num_inputs) const {
  constexpr const char* kWhere = "VectorFitOptions::Validate()";
  if (num_frequencies < 1 || num_outputs < 1 || num_inputs < 1) {
    throw std::invalid_argument(fmt::format(
        "{}: the response must have at least one frequency, output and input; got {} × {} × {}.",
        kWhere, num_frequencies, num_outputs, num_inputs));
  }
  if (order < 0) {
    throw std::invalid_argument(
        fmt::format("{}: order must be >= 0 (0 = automatic); got {}.", kWhere, order));
  }
  if (max_order < 1) {
    throw std::invalid_argument(
        fmt::format("{}: max_order must be >= 1; got {}.", kWhere, max_order));
  }
  const int extra = (fit_d ? 1 : 0) + (fit_e ? 1 : 0);
  if (order > 0 && order + extra > 2 * num_frequencies) {
    throw std::invalid_argument(fmt::format(
        "{}: order {} with {} constant term(s) has more unknowns per entry than the {} real "
        "equations of {} frequencies; use order <= {}.",
        kWhere, order, extra, 2 * num_frequencies, num_frequencies, 2 * num_frequencies - extra));
  }
  if (order == 0 && 1 + extra > 2 * num_frequencies) {
    throw std::invalid_argument(fmt::format(
        "{}: {} frequency(ies) are too few for an automatic order with fit_d and fit_e.", kWhere,
        num_frequencies));
  }
  if (iterations < 0) {
    throw std::invalid_argument(
        fmt::format("{}: iterations must be >= 0; got {}.", kWhere, iterations));
  }
  if (!(realization_growth >= 0.0) || !std::isfinite(realization_growth)) {
    throw std::invalid_argument(fmt::format(
        "{}: realization_growth must be finite and >= 0; got {}.", kWhere, realization_growth));
  }
  if (!(tolerance > 0.0) || !(tolerance < 1.0)) {
    throw std::invalid_argument(
        fmt::format("{}: tolerance must lie in (0, 1); got {}.", kWhere, tolerance));
  }
  if (weight == FitWeight::kUser) {
    if (user_weights.rows() != num_frequencies ||
        user_weights.cols() != static_cast<Eigen::Index>(num_outputs) * num_inputs) {
      throw std::invalid_argument(fmt::format(
          "{}: user_weights must be F × (p·m) = {} × {} for weight = user; got {} × {}.", kWhere,
          num_frequencies, num_outputs * num_inputs, user_weights.rows(), user_weights.cols()));
    }
    for (Eigen::Index c = 0; c < user_weights.cols(); ++c) {
      for (Eigen::Index k = 0; k < user_weights.rows(); ++k) {
        const double w = user_weights(k, c);
        if (!std::isfinite(w) || w < 0.0) {
          throw std::invalid_argument(fmt::format(
              "{}: user_weights({}, {}) must be finite and >= 0; got {}.", kWhere, k, c, w));
        }
      }
      if (!(user_weights.col(c).maxCoeff() > 0.0)) {
        throw std::invalid_argument(fmt::format(
            "{}: user_weights column {} (entry ({}, {})) is all zero; every entry needs a "
            "positive weight.",
            kWhere, c, c % num_outputs, c / num_outputs));
      }
    }
  } else if (user_weights.size() > 0) {
    throw std::invalid_argument(
        fmt::format("{}: user_weights is set ({} × {}) but weight is {}; set weight = user.",
                    kWhere, user_weights.rows(), user_weights.cols(), ToString(weight)));
  }
  if (symmetric && num_outputs != num_inputs) {
    throw std::invalid_argument(
        fmt::format("{}: symmetric needs a square response (p = m); got {} outputs × {} inputs.",
                    kWhere, num_outputs, num_inputs));
  }
}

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

}  // namespace

VectorFitResult VectorFit(const lti::FrequencyResponse& G, const VectorFitOptions& options) {
  const Problem pb = MakeProblem(G, options);
  const int extra = pb.constant_columns();
  OrderFit chosen;
  bool automatic = options.order == 0;
  if (!automatic) {
    chosen = FitOrder(pb, options.order, options);
  } else {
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
  }
  const bool has_e = chosen.model.E.cwiseAbs().maxCoeff() > 0.0;
  chosen.report.message = Message(chosen.report, automatic, has_e);
  lti::Plant plant = MakePlant(
      chosen.model, ChooseRealization(chosen.model, G, options.realization_growth, chosen.report));
  return VectorFitResult{std::move(plant), std::move(chosen.model), std::move(chosen.report)};
}

VectorFitResult VectorFit(const io::FrfMatrix& measured, const VectorFitOptions& options) {
  measured.Validate();
  if (measured.function != io::FunctionType::kFrf &&
      measured.function != io::FunctionType::kTransmissibility) {
    throw std::invalid_argument(
        fmt::format("VectorFit(): measured.function must be frf or transmissibility; got {}.",
                    io::ToString(measured.function)));
  }
  return VectorFit(measured.response, options);
}

}  // namespace metabeam::sysid
