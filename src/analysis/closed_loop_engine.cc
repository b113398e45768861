#include "metabeam/analysis/closed_loop_engine.h"

#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>

#include "internal/lu.h"

namespace metabeam::analysis {
namespace {

using Complex = std::complex<double>;

// Frequencies are processed in chunks so that the per-chunk work arrays stay in L1/L2 cache.
constexpr int kChunk = 64;
// EvaluateMany hands settings to threads in blocks of this many, evaluated chunk by chunk.
constexpr int kSettingsPerBlock = 8;

// The hot kernels are compiled twice, for AVX2+FMA and for the baseline ISA; the loader picks
// the best one the CPU supports, so the binary stays portable.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    !defined(__SANITIZE_ADDRESS__)
#define METABEAM_MULTIVERSION __attribute__((target_clones("arch=haswell", "default")))
#else
#define METABEAM_MULTIVERSION
#endif

// Writes T (rows of x, stride kChunk) as interleaved complex values into t (F×n column-major)
// and T_i/T_j into ratio, for frequencies k0…k0+K−1; inv_re/inv_im receive 1/T_j. Inlined into
// each kernel so that it is compiled for the kernel's instruction set.
[[gnu::always_inline]] inline void StoreTransmissibility(
    int n, int F, int j, int k0, int K, const double* __restrict x_re,
    const double* __restrict x_im, double* __restrict inv_re, double* __restrict inv_im,
    double* __restrict t, double* __restrict ratio) {
  const double* jr = x_re + static_cast<size_t>(j) * kChunk;
  const double* ji = x_im + static_cast<size_t>(j) * kChunk;
  for (int k = 0; k < K; ++k) {
    const double inv = 1.0 / (jr[k] * jr[k] + ji[k] * ji[k]);
    inv_re[k] = jr[k] * inv;
    inv_im[k] = -ji[k] * inv;
  }
  for (int i = 0; i < n; ++i) {
    const double* xr = x_re + static_cast<size_t>(i) * kChunk;
    const double* xi = x_im + static_cast<size_t>(i) * kChunk;
    double* ti = t + 2 * (static_cast<size_t>(i) * F + k0);
    double* qi = ratio + 2 * (static_cast<size_t>(i) * F + k0);
    for (int k = 0; k < K; ++k) {
      ti[2 * k] = xr[k];
      ti[2 * k + 1] = xi[k];
      qi[2 * k] = xr[k] * inv_re[k] - xi[k] * inv_im[k];
      qi[2 * k + 1] = xr[k] * inv_im[k] + xi[k] * inv_re[k];
    }
  }
}

// m[k] −= l[k]·u[k] for k < K, complex numbers in split storage.
[[gnu::always_inline]] inline void SubtractProduct(int K, const double* __restrict lr,
                                                   const double* __restrict li,
                                                   const double* __restrict ur,
                                                   const double* __restrict ui,
                                                   double* __restrict mr, double* __restrict mi) {
  for (int k = 0; k < K; ++k) {
    mr[k] -= lr[k] * ur[k] - li[k] * ui[k];
    mi[k] -= lr[k] * ui[k] + li[k] * ur[k];
  }
}

// x[k] ·= f[k] for k < K, complex numbers in split storage.
[[gnu::always_inline]] inline void MultiplyInPlace(int K, const double* __restrict fr,
                                                   const double* __restrict fi,
                                                   double* __restrict xr, double* __restrict xi) {
  for (int k = 0; k < K; ++k) {
    const double r = xr[k] * fr[k] - xi[k] * fi[k];
    xi[k] = xr[k] * fi[k] + xi[k] * fr[k];
    xr[k] = r;
  }
}

// Step p of an unpivoted elimination of the work matrix m (entry (a, b) at (a·n + b)·kChunk):
// writes 1/M_pp into (ir, ii) and flags in `bad` the frequencies whose pivot is zero or smaller
// than √tau2 times the largest |M_ip| below it, which partial pivoting would have swapped.
[[gnu::always_inline]] inline void PivotStep(int n, int p, int K, double tau2,
                                             const double* __restrict m_re,
                                             const double* __restrict m_im, double* __restrict ir,
                                             double* __restrict ii, int* __restrict bad) {
  const size_t nn = static_cast<size_t>(n);
  const double* pr = m_re + (p * nn + p) * kChunk;
  const double* pi = m_im + (p * nn + p) * kChunk;
  double* below = ii;  // the largest |M_ip|² first; overwritten by Im(1/M_pp) as it is read
  for (int k = 0; k < K; ++k) below[k] = 0.0;
  for (int i = p + 1; i < n; ++i) {
    const double* br = m_re + (i * nn + p) * kChunk;
    const double* bi = m_im + (i * nn + p) * kChunk;
    for (int k = 0; k < K; ++k) {
      const double e = br[k] * br[k] + bi[k] * bi[k];
      below[k] = e > below[k] ? e : below[k];
    }
  }
  for (int k = 0; k < K; ++k) {
    const double piv = pr[k] * pr[k] + pi[k] * pi[k];
    bad[k] |= (!(piv > 0.0) || piv < tau2 * below[k]) ? 1 : 0;
    const double inv = 1.0 / piv;
    ir[k] = pr[k] * inv;
    ii[k] = -pi[k] * inv;
  }
}

// Identical controllers: T_i = Σ_r P_ir λ_r/(1 + c λ_r) over frequencies k0 ≤ k < k1.
// Writes T as interleaved complex values into t (F×n column-major) and the ratios into ratio.
METABEAM_MULTIVERSION
void IdenticalKernel(int n, int F, int j, int k0, int k1, const double* __restrict lam_re,
                     const double* __restrict lam_im, const double* __restrict p_re,
                     const double* __restrict p_im, const double* __restrict c,
                     double* __restrict mu_re, double* __restrict mu_im, double* __restrict acc_re,
                     double* __restrict acc_im, double* __restrict t, double* __restrict ratio) {
  const int K = k1 - k0;
  for (int r = 0; r < n; ++r) {
    const double* lr = lam_re + static_cast<size_t>(r) * F + k0;
    const double* li = lam_im + static_cast<size_t>(r) * F + k0;
    double* mr = mu_re + static_cast<size_t>(r) * kChunk;
    double* mi = mu_im + static_cast<size_t>(r) * kChunk;
    for (int k = 0; k < K; ++k) {
      const double cr = c[2 * (k0 + k)], ci = c[2 * (k0 + k) + 1];
      const double dr = 1.0 + cr * lr[k] - ci * li[k];
      const double di = cr * li[k] + ci * lr[k];
      const double inv = 1.0 / (dr * dr + di * di);
      mr[k] = (lr[k] * dr + li[k] * di) * inv;
      mi[k] = (li[k] * dr - lr[k] * di) * inv;
    }
  }
  for (int i = 0; i < n; ++i) {
    double* ar = acc_re + static_cast<size_t>(i) * kChunk;
    double* ai = acc_im + static_cast<size_t>(i) * kChunk;
    for (int k = 0; k < K; ++k) ar[k] = ai[k] = 0.0;
    for (int r = 0; r < n; ++r) {
      const double* pr = p_re + (static_cast<size_t>(i) * n + r) * F + k0;
      const double* pi = p_im + (static_cast<size_t>(i) * n + r) * F + k0;
      const double* mr = mu_re + static_cast<size_t>(r) * kChunk;
      const double* mi = mu_im + static_cast<size_t>(r) * kChunk;
      for (int k = 0; k < K; ++k) {
        ar[k] += pr[k] * mr[k] - pi[k] * mi[k];
        ai[k] += pr[k] * mi[k] + pi[k] * mr[k];
      }
    }
  }
  // Row 0 of mu is free now: it receives 1/T_j.
  StoreTransmissibility(n, F, j, k0, K, acc_re, acc_im, mu_re, mu_im, t, ratio);
}

// Identical controllers, one ratio: x_q/x_j = Σ_r P_qr μ_r / Σ_r P_jr μ_r over frequencies
// k0 ≤ k < k1, written as interleaved complex values into ratio (length F).
METABEAM_MULTIVERSION
void IdenticalRatioKernel(int n, int F, int j, int q, int k0, int k1,
                          const double* __restrict lam_re, const double* __restrict lam_im,
                          const double* __restrict p_re, const double* __restrict p_im,
                          const double* __restrict c, double* __restrict ratio) {
  const int K = k1 - k0;
  alignas(64) double num_re[kChunk], num_im[kChunk], den_re[kChunk], den_im[kChunk];
  for (int k = 0; k < K; ++k) num_re[k] = num_im[k] = den_re[k] = den_im[k] = 0.0;
  for (int r = 0; r < n; ++r) {
    const double* lr = lam_re + static_cast<size_t>(r) * F + k0;
    const double* li = lam_im + static_cast<size_t>(r) * F + k0;
    const double* qr = p_re + (static_cast<size_t>(q) * n + r) * F + k0;
    const double* qi = p_im + (static_cast<size_t>(q) * n + r) * F + k0;
    const double* jr = p_re + (static_cast<size_t>(j) * n + r) * F + k0;
    const double* ji = p_im + (static_cast<size_t>(j) * n + r) * F + k0;
    for (int k = 0; k < K; ++k) {
      const double cr = c[2 * (k0 + k)], ci = c[2 * (k0 + k) + 1];
      const double dr = 1.0 + cr * lr[k] - ci * li[k];
      const double di = cr * li[k] + ci * lr[k];
      const double inv = 1.0 / (dr * dr + di * di);
      const double mr = (lr[k] * dr + li[k] * di) * inv;
      const double mi = (li[k] * dr - lr[k] * di) * inv;
      num_re[k] += qr[k] * mr - qi[k] * mi;
      num_im[k] += qr[k] * mi + qi[k] * mr;
      den_re[k] += jr[k] * mr - ji[k] * mi;
      den_im[k] += jr[k] * mi + ji[k] * mr;
    }
  }
  double* out = ratio + 2 * static_cast<size_t>(k0);
  for (int k = 0; k < K; ++k) {
    const double inv = 1.0 / (den_re[k] * den_re[k] + den_im[k] * den_im[k]);
    out[2 * k] = (num_re[k] * den_re[k] + num_im[k] * den_im[k]) * inv;
    out[2 * k + 1] = (num_im[k] * den_re[k] - num_re[k] * den_im[k]) * inv;
  }
}

// Per-cell controllers: unpivoted elimination of (I + G C) x = G e_j over frequencies
// k0 ≤ k < k1. Frequencies whose pivots fail the ratio check are flagged in `bad`.
// Work arrays: m_* n·n·kChunk, x_* n·kChunk, inv_* n·kChunk.
METABEAM_MULTIVERSION
void PerCellKernel(int n, int F, int j, int k0, int k1, double tau2, const double* __restrict g_re,
                   const double* __restrict g_im, const double* __restrict c,
                   double* __restrict m_re, double* __restrict m_im, double* __restrict x_re,
                   double* __restrict x_im, double* __restrict inv_re, double* __restrict inv_im,
                   int* __restrict bad, double* __restrict t, double* __restrict ratio) {
  const int K = k1 - k0;
  const size_t nn = static_cast<size_t>(n);
  auto M = [&](double* base, int a, int b) {
    return base + (static_cast<size_t>(a) * nn + b) * kChunk;
  };
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) {
      const double* gr = g_re + (a * nn + b) * F + k0;
      const double* gi = g_im + (a * nn + b) * F + k0;
      const double* cb = c + 2 * (static_cast<size_t>(b) * F + k0);
      double* mr = M(m_re, a, b);
      double* mi = M(m_im, a, b);
      const double diag = a == b ? 1.0 : 0.0;
      for (int k = 0; k < K; ++k) {
        mr[k] = diag + gr[k] * cb[2 * k] - gi[k] * cb[2 * k + 1];
        mi[k] = gr[k] * cb[2 * k + 1] + gi[k] * cb[2 * k];
      }
    }
    const double* gr = g_re + (a * nn + j) * F + k0;
    const double* gi = g_im + (a * nn + j) * F + k0;
    for (int k = 0; k < K; ++k) {
      x_re[a * kChunk + k] = gr[k];
      x_im[a * kChunk + k] = gi[k];
    }
  }
  for (int k = 0; k < K; ++k) bad[k] = 0;
  for (int p = 0; p < n; ++p) {
    double* ir = inv_re + p * kChunk;
    double* ii = inv_im + p * kChunk;
    PivotStep(n, p, K, tau2, m_re, m_im, ir, ii, bad);
    for (int i = p + 1; i < n; ++i) {
      double* lr_row = M(m_re, i, p);
      double* li_row = M(m_im, i, p);
      for (int k = 0; k < K; ++k) {  // l = M_ip / M_pp, kept in place of M_ip
        const double lr = lr_row[k] * ir[k] - li_row[k] * ii[k];
        const double li = lr_row[k] * ii[k] + li_row[k] * ir[k];
        lr_row[k] = lr;
        li_row[k] = li;
      }
      for (int b = p + 1; b < n; ++b)
        SubtractProduct(K, lr_row, li_row, M(m_re, p, b), M(m_im, p, b), M(m_re, i, b),
                        M(m_im, i, b));
      SubtractProduct(K, lr_row, li_row, x_re + p * kChunk, x_im + p * kChunk, x_re + i * kChunk,
                      x_im + i * kChunk);
    }
  }
  for (int p = n - 1; p >= 0; --p) {
    double* xr = x_re + p * kChunk;
    double* xi = x_im + p * kChunk;
    for (int b = p + 1; b < n; ++b)
      SubtractProduct(K, M(m_re, p, b), M(m_im, p, b), x_re + b * kChunk, x_im + b * kChunk, xr,
                      xi);
    MultiplyInPlace(K, inv_re + p * kChunk, inv_im + p * kChunk, xr, xi);
  }
  // Row 0 of inv is free now: it receives 1/T_j.
  StoreTransmissibility(n, F, j, k0, K, x_re, x_im, inv_re, inv_im, t, ratio);
}

// Per-cell controllers on a complex-symmetric G (reciprocal plants): since
// I + G C = (C⁻¹ + G) C, T = C⁻¹ (C⁻¹ + G)⁻¹ G e_j, and C⁻¹ + G is complex symmetric, so an
// unpivoted LDLᵀ over the lower triangle does the work of the LU with about half the flops.
// Frequencies with a zero controller value or a failed pivot check are flagged in `bad`.
// Work arrays as PerCellKernel; only the lower triangle of m_* is used.
METABEAM_MULTIVERSION
void SymmetricKernel(int n, int F, int j, int k0, int k1, double tau2,
                     const double* __restrict g_re, const double* __restrict g_im,
                     const double* __restrict c, double* __restrict m_re, double* __restrict m_im,
                     double* __restrict x_re, double* __restrict x_im, double* __restrict inv_re,
                     double* __restrict inv_im, int* __restrict bad, double* __restrict t,
                     double* __restrict ratio) {
  const int K = k1 - k0;
  const size_t nn = static_cast<size_t>(n);
  auto M = [&](double* base, int a, int b) {
    return base + (static_cast<size_t>(a) * nn + b) * kChunk;
  };
  for (int k = 0; k < K; ++k) bad[k] = 0;
  // 1/c_a into the diagonal of M, the lower triangle of G below it, and x = G e_j.
  for (int a = 0; a < n; ++a) {
    const double* ca = c + 2 * (static_cast<size_t>(a) * F + k0);
    double* dr = M(m_re, a, a);
    double* di = M(m_im, a, a);
    const double* gr = g_re + (a * nn + a) * F + k0;
    const double* gi = g_im + (a * nn + a) * F + k0;
    for (int k = 0; k < K; ++k) {
      const double cr = ca[2 * k], ci = ca[2 * k + 1];
      const double inv = 1.0 / (cr * cr + ci * ci);
      // C_a = 0 (a cell switched off) or so small that 1/|C_a|² overflows: no C⁻¹ here.
      bad[k] |= inv <= std::numeric_limits<double>::max() ? 0 : 1;
      dr[k] = gr[k] + cr * inv;
      di[k] = gi[k] - ci * inv;
    }
    for (int b = 0; b < a; ++b) {
      const double* sr = g_re + (a * nn + b) * F + k0;
      const double* si = g_im + (a * nn + b) * F + k0;
      double* mr = M(m_re, a, b);
      double* mi = M(m_im, a, b);
      for (int k = 0; k < K; ++k) {
        mr[k] = sr[k];
        mi[k] = si[k];
      }
    }
    const double* xr = g_re + (a * nn + j) * F + k0;
    const double* xi = g_im + (a * nn + j) * F + k0;
    for (int k = 0; k < K; ++k) {
      x_re[a * kChunk + k] = xr[k];
      x_im[a * kChunk + k] = xi[k];
    }
  }
  for (int p = 0; p < n; ++p) {
    double* ir = inv_re + p * kChunk;
    double* ii = inv_im + p * kChunk;
    PivotStep(n, p, K, tau2, m_re, m_im, ir, ii, bad);
    // Rows from the bottom up: row i needs the unscaled u_bp = M_bp of the rows b ≤ i, which
    // are replaced by l_bp = u_bp/d_p only once row b itself is done.
    double l_re[kChunk], l_im[kChunk];
    for (int i = n - 1; i > p; --i) {
      double* ur_i = M(m_re, i, p);
      double* ui_i = M(m_im, i, p);
      for (int k = 0; k < K; ++k) {
        l_re[k] = ur_i[k] * ir[k] - ui_i[k] * ii[k];
        l_im[k] = ur_i[k] * ii[k] + ui_i[k] * ir[k];
      }
      for (int b = p + 1; b <= i; ++b)
        SubtractProduct(K, l_re, l_im, M(m_re, b, p), M(m_im, b, p), M(m_re, i, b), M(m_im, i, b));
      SubtractProduct(K, l_re, l_im, x_re + p * kChunk, x_im + p * kChunk, x_re + i * kChunk,
                      x_im + i * kChunk);
      for (int k = 0; k < K; ++k) {
        ur_i[k] = l_re[k];
        ui_i[k] = l_im[k];
      }
    }
  }
  // z = L⁻ᵀ D⁻¹ y, then T = C⁻¹ z.
  for (int p = n - 1; p >= 0; --p) {
    double* xr = x_re + p * kChunk;
    double* xi = x_im + p * kChunk;
    MultiplyInPlace(K, inv_re + p * kChunk, inv_im + p * kChunk, xr, xi);
    for (int i = p + 1; i < n; ++i)
      SubtractProduct(K, M(m_re, i, p), M(m_im, i, p), x_re + i * kChunk, x_im + i * kChunk, xr,
                      xi);
  }
  for (int a = 0; a < n; ++a) {
    const double* ca = c + 2 * (static_cast<size_t>(a) * F + k0);
    double* xr = x_re + a * kChunk;
    double* xi = x_im + a * kChunk;
    for (int k = 0; k < K; ++k) {  // z_a / c_a
      const double cr = ca[2 * k], ci = ca[2 * k + 1];
      const double inv = 1.0 / (cr * cr + ci * ci);
      const double r = (xr[k] * cr + xi[k] * ci) * inv;
      xi[k] = (xi[k] * cr - xr[k] * ci) * inv;
      xr[k] = r;
    }
  }
  // Row 0 of inv is free now: it receives 1/T_j.
  StoreTransmissibility(n, F, j, k0, K, x_re, x_im, inv_re, inv_im, t, ratio);
}

// Per-thread scratch, grown once and reused so that evaluations do not allocate.
struct Workspace {
  std::vector<double> a, b, c, d, e, f;
  std::vector<int> bad;
  Eigen::MatrixXcd controller;
  std::vector<Eigen::MatrixXcd> block_controllers;
  Transmissibility transmissibility;  // EvaluateRatio's full evaluation of a per-cell bank
  void Reserve(int n) {
    const size_t nn = static_cast<size_t>(n) * n * kChunk, nk = static_cast<size_t>(n) * kChunk;
    if (a.size() < nn) {
      a.resize(nn);
      b.resize(nn);
    }
    if (c.size() < nk) {
      c.resize(nk);
      d.resize(nk);
      e.resize(nk);
      f.resize(nk);
    }
    if (bad.size() < static_cast<size_t>(kChunk)) bad.resize(kChunk);
  }
};

Workspace& ThreadWorkspace() {
  thread_local Workspace ws;
  return ws;
}

}  // namespace

double EigenvectorCondition(const Eigen::MatrixXcd& V, const Eigen::MatrixXcd& V_inverse) {
  // maxCoeff() passes over NaN, so a non-finite entry is caught first.
  if (!V.allFinite() || !V_inverse.allFinite()) return std::numeric_limits<double>::infinity();
  const double cond =
      V.cwiseAbs().colwise().sum().maxCoeff() * V_inverse.cwiseAbs().colwise().sum().maxCoeff();
  return std::isfinite(cond) ? cond : std::numeric_limits<double>::infinity();
}

void ClosedLoopEngineOptions::Validate() const {
  if (!(max_eigenvector_condition >= 1.0)) {
    throw std::invalid_argument(
        fmt::format("ClosedLoopEngineOptions: max_eigenvector_condition must be >= 1; got {}.",
                    max_eigenvector_condition));
  }
  if (!(min_pivot_ratio > 0.0 && min_pivot_ratio <= 1.0)) {
    throw std::invalid_argument(fmt::format(
        "ClosedLoopEngineOptions: min_pivot_ratio must be in (0, 1]; got {}.", min_pivot_ratio));
  }
}

ClosedLoopEngine::ClosedLoopEngine(const lti::FrequencyResponse& G, int excitation,
                                   ClosedLoopEngineOptions options)
    : n_(G.num_inputs()),
      F_(G.num_frequencies()),
      excitation_(excitation),
      options_(options),
      grid_(G.grid()),
      G_(G) {
  options_.Validate();
  if (G.num_outputs() != G.num_inputs() || n_ < 1) {
    throw std::invalid_argument(fmt::format("ClosedLoopEngine(): G must be square n×n; got {}×{}.",
                                            G.num_outputs(), G.num_inputs()));
  }
  if (excitation < 0 || excitation >= n_) {
    throw std::invalid_argument(fmt::format(
        "ClosedLoopEngine(): excitation must be a cell in 1…{}; got {}.", n_, excitation + 1));
  }
  const size_t n = n_, F = F_;
  g_re_.resize(n * n * F);
  g_im_.resize(n * n * F);
  lam_re_.resize(n * F);
  lam_im_.resize(n * F);
  p_re_.assign(n * n * F, 0.0);
  p_im_.assign(n * n * F, 0.0);
  Eigen::ComplexEigenSolver<Eigen::MatrixXcd> es(n_);
  // G is taken as symmetric when its asymmetry is below this fraction of its largest entry at
  // every frequency: using the lower triangle is then a backward perturbation of that normwise
  // size, the same kind and order as the backward error of the LU reference itself (measured
  // 5e-16 on the seed plant; entry by entry, small entries near a zero differ by up to 5e-12 of
  // themselves, which a pairwise test would wrongly call asymmetric).
  constexpr double kMaxAsymmetry = 1e-14;
  symmetric_ = options_.use_symmetric_route;
  for (int k = 0; k < F_; ++k) {
    const auto Gk = G.Matrix(k);
    if (symmetric_ && !((Gk - Gk.transpose()).cwiseAbs().maxCoeff() <=
                        kMaxAsymmetry * Gk.cwiseAbs().maxCoeff())) {
      symmetric_ = false;
    }
    for (size_t a = 0; a < n; ++a)
      for (size_t b = 0; b < n; ++b) {
        g_re_[(a * n + b) * F + k] = Gk(a, b).real();
        g_im_[(a * n + b) * F + k] = Gk(a, b).imag();
      }
    es.compute(Gk);
    bool ok = es.info() == Eigen::Success;
    Eigen::MatrixXcd Vinv;
    if (ok) {
      const Eigen::MatrixXcd& V = es.eigenvectors();
      Eigen::PartialPivLU<Eigen::MatrixXcd> lu(V);
      Vinv = lu.inverse();
      ok = EigenvectorCondition(V, Vinv) <= options_.max_eigenvector_condition;
    }
    if (!ok) {
      fallback_.push_back(k);
      for (size_t r = 0; r < n; ++r) lam_re_[r * F + k] = lam_im_[r * F + k] = 0.0;
      continue;
    }
    const Eigen::MatrixXcd& V = es.eigenvectors();
    const Eigen::VectorXcd w = Vinv.col(excitation_);
    for (size_t r = 0; r < n; ++r) {
      lam_re_[r * F + k] = es.eigenvalues()[r].real();
      lam_im_[r * F + k] = es.eigenvalues()[r].imag();
      for (size_t i = 0; i < n; ++i) {
        const Complex p = V(i, r) * w[r];
        p_re_[(i * n + r) * F + k] = p.real();
        p_im_[(i * n + r) * F + k] = p.imag();
      }
    }
  }
  num_fallbacks_ = static_cast<int>(fallback_.size());
}

void ClosedLoopEngine::PrepareOutput(Transmissibility* out) const {
  if (out->grid.size() != F_ || out->grid.omega() != grid_.omega()) out->grid = grid_;
  out->excitation = excitation_;
  if (out->response.rows() != F_ || out->response.cols() != n_) out->response.resize(F_, n_);
  if (out->ratio.rows() != F_ || out->ratio.cols() != n_) out->ratio.resize(F_, n_);
}

Eigen::VectorXcd ClosedLoopEngine::SolveAt(int k, const std::complex<double>* c,
                                           bool identical) const {
  const auto Gk = G_.Matrix(k);
  Eigen::MatrixXcd M(n_, n_);
  for (int b = 0; b < n_; ++b)
    M.col(b) = Gk.col(b) * c[k + static_cast<size_t>(identical ? 0 : b) * F_];
  M.diagonal().array() += 1.0;
  Eigen::PartialPivLU<Eigen::MatrixXcd> lu(M);
  if (internal::HasUnusablePivot(lu)) {
    throw std::runtime_error(
        fmt::format("ClosedLoopEngine: I + G·C is singular at {:.6g} Hz.", grid_[k] / lti::kTwoPi));
  }
  Eigen::VectorXcd T = lu.solve(Gk.col(excitation_));
  if (!(std::abs(T[excitation_]) > 0.0)) {
    throw std::runtime_error(
        fmt::format("ClosedLoopEngine: x_{} is 0 at {:.6g} Hz; the ratios have no value there.",
                    excitation_ + 1, grid_[k] / lti::kTwoPi));
  }
  return T;
}

void ClosedLoopEngine::SolveByLu(int k, const Setting& setting) const {
  Transmissibility* out = setting.out;
  const Eigen::VectorXcd T = SolveAt(k, setting.c, setting.identical);
  out->response.row(k) = T.transpose();
  out->ratio.row(k) = T.transpose() / T[excitation_];
  out->ratio(k, excitation_) = 1.0;
}

bool ClosedLoopEngine::HasZero(const std::complex<double>* c, int k0, int k1) const {
  for (int a = 0; a < n_; ++a)
    for (int k = k0; k < k1; ++k)
      if (c[k + static_cast<size_t>(a) * F_] == std::complex<double>(0.0, 0.0)) return true;
  return false;
}

void ClosedLoopEngine::EvaluateBlock(const Setting* settings, int count) const {
  Workspace& ws = ThreadWorkspace();
  ws.Reserve(n_);
  for (int s = 0; s < count; ++s) PrepareOutput(settings[s].out);
  const double tau2 = options_.min_pivot_ratio * options_.min_pivot_ratio;
  // Chunk-major order: one chunk of the cached plant data serves every setting of the block
  // while it is in cache.
  for (int k0 = 0; k0 < F_; k0 += kChunk) {
    const int k1 = std::min(F_, k0 + kChunk);
    for (int s = 0; s < count; ++s) {
      const Setting& set = settings[s];
      const double* c = reinterpret_cast<const double*>(set.c);
      double* t = reinterpret_cast<double*>(set.out->response.data());
      double* q = reinterpret_cast<double*>(set.out->ratio.data());
      if (set.identical) {
        IdenticalKernel(n_, F_, excitation_, k0, k1, lam_re_.data(), lam_im_.data(), p_re_.data(),
                        p_im_.data(), c, ws.c.data(), ws.d.data(), ws.e.data(), ws.f.data(), t, q);
      } else {
        (symmetric_ && !HasZero(set.c, k0, k1) ? SymmetricKernel : PerCellKernel)(
            n_, F_, excitation_, k0, k1, tau2, g_re_.data(), g_im_.data(), c, ws.a.data(),
            ws.b.data(), ws.c.data(), ws.d.data(), ws.e.data(), ws.f.data(), ws.bad.data(), t, q);
        for (int k = 0; k < k1 - k0; ++k)
          if (ws.bad[k]) SolveByLu(k0 + k, set);
      }
    }
  }
  for (int s = 0; s < count; ++s) {
    const Setting& set = settings[s];
    if (set.identical)
      for (int k : fallback_) SolveByLu(k, set);
    for (int k = 0; k < F_; ++k) set.out->ratio(k, excitation_) = 1.0;
  }
}

void ClosedLoopEngine::EvaluateIdentical(const Eigen::VectorXcd& c, Transmissibility* out) const {
  if (c.size() != F_) {
    throw std::invalid_argument(fmt::format(
        "ClosedLoopEngine::EvaluateIdentical(): c must have {} entries (one per frequency); got "
        "{}.",
        F_, c.size()));
  }
  const Setting setting{true, c.data(), out};
  EvaluateBlock(&setting, 1);
}

void ClosedLoopEngine::EvaluatePerCell(const Eigen::MatrixXcd& c, Transmissibility* out) const {
  if (c.rows() != F_ || c.cols() != n_) {
    throw std::invalid_argument(fmt::format(
        "ClosedLoopEngine::EvaluatePerCell(): c must be {}×{} (frequencies × cells); got {}×{}.",
        F_, n_, c.rows(), c.cols()));
  }
  const Setting setting{false, c.data(), out};
  EvaluateBlock(&setting, 1);
}

void ClosedLoopEngine::ControllerResponse(const control::ControllerBank& bank,
                                          Eigen::MatrixXcd* c) const {
  if (bank.size() != n_) {
    throw std::invalid_argument(
        fmt::format("ClosedLoopEngine: the bank must have one controller per cell ({}); got {}.",
                    n_, bank.size()));
  }
  if (bank.IsIdentical()) {
    if (c->rows() != F_ || c->cols() != 1) c->resize(F_, 1);
    for (int k = 0; k < F_; ++k) (*c)(k, 0) = bank[0].EvaluateAt(grid_[k]);
  } else {
    bank.Evaluate(grid_, c);
  }
}

void ClosedLoopEngine::Evaluate(const control::ControllerBank& bank, Transmissibility* out) const {
  Workspace& ws = ThreadWorkspace();
  ControllerResponse(bank, &ws.controller);
  const Setting setting{bank.IsIdentical(), ws.controller.data(), out};
  EvaluateBlock(&setting, 1);
}

void ClosedLoopEngine::EvaluateRatio(const control::ControllerBank& bank, int k,
                                     Eigen::VectorXcd* ratio) const {
  if (k < 0 || k >= n_) {
    throw std::invalid_argument(
        fmt::format("ClosedLoopEngine::EvaluateRatio(): the sensor must be a cell in 1…{}; got {}.",
                    n_, k + 1));
  }
  if (ratio->size() != F_) ratio->resize(F_);
  Workspace& ws = ThreadWorkspace();
  if (!bank.IsIdentical()) {
    Evaluate(bank, &ws.transmissibility);
    *ratio = ws.transmissibility.ratio.col(k);
    return;
  }
  ControllerResponse(bank, &ws.controller);
  if (k == excitation_) {
    ratio->setOnes();
    return;
  }
  const double* c = reinterpret_cast<const double*>(ws.controller.data());
  double* out = reinterpret_cast<double*>(ratio->data());
  for (int k0 = 0; k0 < F_; k0 += kChunk) {
    IdenticalRatioKernel(n_, F_, excitation_, k, k0, std::min(F_, k0 + kChunk), lam_re_.data(),
                         lam_im_.data(), p_re_.data(), p_im_.data(), c, out);
  }
  for (int f : fallback_) {
    const Eigen::VectorXcd T = SolveAt(f, ws.controller.data(), true);
    (*ratio)(f) = T[k] / T[excitation_];
  }
}

void ClosedLoopEngine::EvaluateMany(const std::vector<control::ControllerBank>& banks,
                                    std::vector<Transmissibility>* out, int threads) const {
  const int count = static_cast<int>(banks.size());
  out->resize(banks.size());
  const int blocks = (count + kSettingsPerBlock - 1) / kSettingsPerBlock;
  const int use = threads > 0 ? threads : omp_get_max_threads();
  // Exceptions must not leave an OpenMP region; the first one is kept and rethrown.
  std::mutex error_mutex;  // not `omp critical`: see RunSweep (sweep.cc)
  std::exception_ptr error;
#pragma omp parallel for num_threads(use) schedule(dynamic, 1)
  for (int b = 0; b < blocks; ++b) {
    try {
      Workspace& ws = ThreadWorkspace();
      const int first = b * kSettingsPerBlock;
      const int size = std::min(kSettingsPerBlock, count - first);
      if (static_cast<int>(ws.block_controllers.size()) < size) ws.block_controllers.resize(size);
      Setting settings[kSettingsPerBlock];
      for (int s = 0; s < size; ++s) {
        const control::ControllerBank& bank = banks[first + s];
        ControllerResponse(bank, &ws.block_controllers[s]);
        settings[s] = {bank.IsIdentical(), ws.block_controllers[s].data(), &(*out)[first + s]};
      }
      EvaluateBlock(settings, size);
    } catch (...) {
      const std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
}

std::vector<Transmissibility> ClosedLoopEngine::EvaluateMany(
    const std::vector<control::ControllerBank>& banks, int threads) const {
  std::vector<Transmissibility> out;
  EvaluateMany(banks, &out, threads);
  return out;
}

}  // namespace metabeam::analysis
