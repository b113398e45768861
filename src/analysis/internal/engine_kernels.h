#pragma once
// The closed-loop engine's kernels (ClosedLoopEngine, closed_loop_engine.h), each compiled for
// AVX2+FMA and for the baseline ISA. Frequencies are processed in chunks of kChunk; cached plant
// data is in structure-of-arrays form over frequencies (entry (a, b) of frequency k at
// (a·n + b)·F + k), work arrays over a chunk (entry (a, b) at (a·n + b)·kChunk + k), complex
// inputs and outputs interleaved (c: F×1 or F×n column-major; t, ratio: F×n column-major).

namespace metabeam::analysis::kernels {

// Frequencies are processed in chunks so that the per-chunk work arrays stay in L1/L2 cache.
constexpr int kChunk = 64;

// Identical controllers: T_i = Σ_r P_ir λ_r/(1 + c λ_r) over frequencies k0 ≤ k < k1.
// Writes T as interleaved complex values into t (F×n column-major) and the ratios into ratio.
void IdenticalKernel(int n, int F, int j, int k0, int k1, const double* __restrict lam_re,
                     const double* __restrict lam_im, const double* __restrict p_re,
                     const double* __restrict p_im, const double* __restrict c,
                     double* __restrict mu_re, double* __restrict mu_im, double* __restrict acc_re,
                     double* __restrict acc_im, double* __restrict t, double* __restrict ratio);

// Identical controllers, one ratio: x_q/x_j = Σ_r P_qr μ_r / Σ_r P_jr μ_r over frequencies
// k0 ≤ k < k1, written as interleaved complex values into ratio (length F).
void IdenticalRatioKernel(int n, int F, int j, int q, int k0, int k1,
                          const double* __restrict lam_re, const double* __restrict lam_im,
                          const double* __restrict p_re, const double* __restrict p_im,
                          const double* __restrict c, double* __restrict ratio);

// Per-cell controllers: unpivoted elimination of (I + G C) x = G e_j over frequencies
// k0 ≤ k < k1. Frequencies whose pivots fail the ratio check are flagged in `bad`.
// Work arrays: m_* n·n·kChunk, x_* n·kChunk, inv_* n·kChunk.
void PerCellKernel(int n, int F, int j, int k0, int k1, double tau2, const double* __restrict g_re,
                   const double* __restrict g_im, const double* __restrict c,
                   double* __restrict m_re, double* __restrict m_im, double* __restrict x_re,
                   double* __restrict x_im, double* __restrict inv_re, double* __restrict inv_im,
                   int* __restrict bad, double* __restrict t, double* __restrict ratio);

// Per-cell controllers on a complex-symmetric G (reciprocal plants): since
// I + G C = (C⁻¹ + G) C, T = C⁻¹ (C⁻¹ + G)⁻¹ G e_j, and C⁻¹ + G is complex symmetric, so an
// unpivoted LDLᵀ over the lower triangle does the work of the LU with about half the flops.
// Frequencies with a zero controller value or a failed pivot check are flagged in `bad`.
// Work arrays as PerCellKernel; only the lower triangle of m_* is used.
void SymmetricKernel(int n, int F, int j, int k0, int k1, double tau2,
                     const double* __restrict g_re, const double* __restrict g_im,
                     const double* __restrict c, double* __restrict m_re, double* __restrict m_im,
                     double* __restrict x_re, double* __restrict x_im, double* __restrict inv_re,
                     double* __restrict inv_im, int* __restrict bad, double* __restrict t,
                     double* __restrict ratio);

}  // namespace metabeam::analysis::kernels
