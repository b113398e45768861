// Relaxed pole relocation (Gustavsen & Semlyen 1999, Gustavsen 2006) in the fast MIMO form of
// Deschrijver et al. 2008, and the least-squares residues of fixed poles.

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <vector>

#include "metabeam/error.h"
#include "sysid/internal/vector_fit_core.h"

namespace metabeam::sysid::internal {
namespace {

// Below this |d̃| the relaxed solution is close to the trivial σ = 0 and the zeros of σ are
// meaningless; the step is re-solved with d̃ fixed to 1, the classical non-relaxed form.
constexpr double kRelaxedFloor = 1e-8;
// A relocated pole on the imaginary axis is moved this far (relative to max(|a|, ω_max)) into
// the left half plane, so that the basis stays finite on the grid.
constexpr double kAxisOffset = 1e-9;
// Relative rank threshold of the residue least squares (columns equilibrated): below it a
// column is numerically a combination of the others, e.g. two merged poles.
constexpr double kRankThreshold = 1e-13;
// Entries are split over OpenMP threads only when a step's flop count (about 6 · P · 2F · n²)
// exceeds this: below it, waking the threads costs more than they save.
constexpr double kParallelFlops = 2e7;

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

// Scales A's columns to unit norm in place and returns the scales (1 for a zero column): the
// least-squares solution of the scaled problem divided by them solves the original one, and
// the QR's rank decision no longer depends on the basis functions' magnitudes.
VectorXd EquilibrateColumns(MatrixXd& A) {
  VectorXd norms = A.colwise().norm().transpose();
  for (Eigen::Index c = 0; c < norms.size(); ++c)
    if (!(norms[c] > 0.0)) norms[c] = 1.0;
  A = A * norms.cwiseInverse().asDiagonal();
  return norms;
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

}  // namespace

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
    const VectorXd norms = EquilibrateColumns(A);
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
    const VectorXd norms = EquilibrateColumns(A);
    Eigen::ColPivHouseholderQR<MatrixXd> qr(A);
    qr.setThreshold(kRankThreshold);
    if (qr.rank() < n0) ++deficient;
    const VectorXd x = qr.solve(b).cwiseQuotient(norms);
    for (int e : groups[g]) out.X.col(e) = x;
  }
  out.rank_deficient = deficient > 0;
  return out;
}

}  // namespace metabeam::sysid::internal
