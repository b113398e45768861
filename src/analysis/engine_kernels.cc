#include "analysis/internal/engine_kernels.h"

namespace metabeam::analysis::kernels {
namespace {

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

}  // namespace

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

#undef METABEAM_MULTIVERSION

}  // namespace metabeam::analysis::kernels
