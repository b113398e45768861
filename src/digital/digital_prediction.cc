// The digital loop's predictions: its exact transmissibility and base response at the loop's
// rate, its closed-loop z-domain model and stability (sampled_loop.h).

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "digital/internal/check_biquads.h"
#include "internal/crossing.h"
#include "metabeam/digital/excitation.h"
#include "metabeam/digital/sampled_loop.h"

namespace metabeam::digital {

using internal::CheckBiquads;

analysis::Transmissibility PredictDigitalTransmissibility(const LoopKernel& kernel,
                                                          const std::vector<Biquad>& biquads,
                                                          int delay_samples,
                                                          const lti::FrequencyGrid& grid,
                                                          int excitation) {
  CheckBiquads(kernel, biquads);
  const int n = kernel.num_cells(), F = grid.size();
  const double nyquist = std::numbers::pi * kernel.fs_hz();
  for (int f = 0; f < F; ++f) {
    if (!(std::abs(grid.omega()(f)) < nyquist)) {
      throw std::invalid_argument(fmt::format(
          "the digital prediction needs frequencies below the Nyquist frequency {} Hz; the grid "
          "has {} Hz.",
          kernel.fs_hz() / 2, grid.omega()(f) / (2 * std::numbers::pi)));
    }
  }
  lti::FrequencyResponse G(grid, n, n);
#pragma omp parallel for schedule(static)
  for (int f = 0; f < F; ++f) G.Matrix(f) = kernel.Response(grid.omega()(f));
  return analysis::ClosedLoopTransmissibility(
      G, DigitalLoopGains(biquads, kernel.fs_hz(), delay_samples, grid), excitation);
}

Eigen::MatrixXcd DigitalLoopGains(const std::vector<Biquad>& biquads, double fs_hz,
                                  int delay_samples, const lti::FrequencyGrid& grid) {
  const int n = static_cast<int>(biquads.size()), F = grid.size();
  Eigen::MatrixXcd c(F, n);
  for (int f = 0; f < F; ++f) {
    const double w = grid.omega()(f);
    const std::complex<double> lag = std::polar(1.0, -w * delay_samples / fs_hz);
    for (int i = 0; i < n; ++i) c(f, i) = biquads[i].Response(w, fs_hz) * lag;
  }
  return c;
}

analysis::BaseResponse PredictDigitalBaseResponse(const SampledLoop& loop,
                                                  const lti::FrequencyGrid& grid,
                                                  const Eigen::MatrixXcd& gains) {
  return PredictDigitalBaseResponses(loop, grid, {gains}).front();
}

std::vector<analysis::BaseResponse> PredictDigitalBaseResponses(
    const SampledLoop& loop, const lti::FrequencyGrid& grid,
    const std::vector<Eigen::MatrixXcd>& gains) {
  const LoopKernel& fine = loop.base_kernel();
  const LoopKernel& coarse = loop.kernel();
  const int n = loop.num_cells(), F = grid.size(), M = loop.base_rate_multiple();
  const double fs = coarse.fs_hz(), h = 1.0 / fine.fs_hz();
  for (const Eigen::MatrixXcd& g : gains) {
    if (g.rows() != F || g.cols() != n) {
      throw std::invalid_argument(
          fmt::format("PredictDigitalBaseResponse(): the loop gains must be {}×{}; got {}×{}.", F,
                      n, g.rows(), g.cols()));
    }
  }
  for (int f = 0; f < F; ++f) {
    if (!(std::abs(grid.omega()(f)) < std::numbers::pi * fs)) {
      throw std::invalid_argument(fmt::format(
          "the digital prediction needs frequencies below the Nyquist frequency {} Hz; the grid "
          "has {} Hz.",
          fs / 2, grid.omega()(f) / (2 * std::numbers::pi)));
    }
  }
  // The widened digital loop, once for every set of gains.
  lti::FrequencyResponse W(grid, n + 1, n + 1);
#pragma omp parallel for schedule(static)
  for (int f = 0; f < F; ++f) {
    const double w = grid.omega()(f);
    const Eigen::MatrixXcd Ff = fine.Response(w);
    std::complex<double> hold = 0.0;
    for (int s = 0; s < M; ++s) hold += std::polar(1.0 / M, -w * h * s);
    auto Wf = W.Matrix(f);
    Wf.topLeftCorner(n, n) = coarse.Response(w);
    Wf.col(n) = Ff.col(n);
    Wf.row(n).head(n) = Ff.row(n).head(n) * hold;
  }
  std::vector<analysis::BaseResponse> out;
  for (const Eigen::MatrixXcd& g : gains) {
    analysis::BaseResponse r = analysis::ClosedLoopBaseResponse(W, g);
    for (int f = 0; f < F; ++f) {
      // The base reading lags the applied acceleration by one step.
      const std::complex<double> lead = std::polar(1.0, grid.omega()(f) * h);
      r.sensors.row(f) *= lead;
      r.tip(f) *= lead;
    }
    out.push_back(std::move(r));
  }
  return out;
}

DiscreteClosedLoop CloseDigitalLoop(const LoopKernel& kernel, const std::vector<Biquad>& biquads,
                                    int delay_samples, int excitation) {
  CheckBiquads(kernel, biquads);
  const int n = kernel.num_cells(), N = kernel.num_states(), L = delay_samples;
  // States: x (N), biquad (s1, s2) per cell (2n), delay line q_1…q_L per cell (nL; q_1 the
  // newest), held command p = u[k−1] (n).
  const int ox = 0, os = N, oq = N + 2 * n, op = oq + n * L, M = op + n;
  const Eigen::MatrixXd& Gam = kernel.Gamma();
  // y = C x + D p, as rows over w.
  Eigen::MatrixXd Y = Eigen::MatrixXd::Zero(n, M);
  Y.middleCols(ox, N) = kernel.C();
  Y.middleCols(op, n) = kernel.D();
  // v_i = b0 y_i + s1_i; command c = e_exc d − v.
  Eigen::MatrixXd V = Eigen::MatrixXd::Zero(n, M);
  for (int i = 0; i < n; ++i) {
    V.row(i) = biquads[i].b0 * Y.row(i);
    V(i, os + 2 * i) += 1.0;
  }
  Eigen::MatrixXd Cc = -V;  // c = Cc w + Bc d
  Eigen::VectorXd Bc = Eigen::VectorXd::Zero(n);
  Bc(excitation) = 1.0;
  // The applied command u = q_L (the oldest) or, without delay, c.
  Eigen::MatrixXd U = Eigen::MatrixXd::Zero(n, M);
  Eigen::VectorXd Bu = Eigen::VectorXd::Zero(n);
  if (L == 0) {
    U = Cc;
    Bu = Bc;
  } else {
    for (int i = 0; i < n; ++i) U(i, oq + i * L + (L - 1)) = 1.0;
  }
  DiscreteClosedLoop cl;
  cl.A = Eigen::MatrixXd::Zero(M, M);
  cl.B = Eigen::MatrixXd::Zero(M, 1);
  cl.A.block(ox, ox, N, N) = kernel.Phi();
  cl.A.middleRows(ox, N) += Gam * U;
  cl.B.middleRows(ox, N) += Gam * Bu;
  for (int i = 0; i < n; ++i) {
    const Biquad& b = biquads[i];
    // s1' = b1 y − a1 v + s2;  s2' = b2 y − a2 v.
    cl.A.row(os + 2 * i) = b.b1 * Y.row(i) - b.a1 * V.row(i);
    cl.A(os + 2 * i, os + 2 * i + 1) += 1.0;
    cl.A.row(os + 2 * i + 1) = b.b2 * Y.row(i) - b.a2 * V.row(i);
    for (int j = 0; j < L; ++j) {
      const int r = oq + i * L + j;
      if (j == 0) {
        cl.A.row(r) = Cc.row(i);
        cl.B(r, 0) = Bc(i);
      } else {
        cl.A(r, r - 1) = 1.0;
      }
    }
    cl.A.row(op + i) = U.row(i);
    cl.B(op + i, 0) = Bu(i);
  }
  cl.C = Y;
  return cl;
}

DigitalStability AnalyzeDigitalStability(const LoopKernel& kernel,
                                         const std::vector<Biquad>& biquads, int delay_samples,
                                         double max_scale) {
  auto radius = [&](double kappa) {
    std::vector<Biquad> scaled = biquads;
    for (Biquad& b : scaled) {
      b.b0 *= kappa;
      b.b1 *= kappa;
      b.b2 *= kappa;
    }
    const DiscreteClosedLoop cl = CloseDigitalLoop(kernel, scaled, delay_samples);
    return cl.A.eigenvalues().cwiseAbs().maxCoeff();
  };
  DigitalStability s;
  s.spectral_radius = radius(1.0);
  s.stable = s.spectral_radius < 1.0;
  const double r_zero = radius(0.0);
  if (r_zero >= 1.0) {
    s.limit_status = control::GainLimitStatus::kUnstableAtZero;
    s.gain_scale_limit = 0.0;
    return s;
  }
  // Bracket by doubling from 1, then narrow the bracket on ρ − 1 (negative where stable).
  double lo = 0.0, hi = 1.0, r_lo = r_zero, r_hi = s.spectral_radius;
  if (s.stable) {
    lo = 1.0;
    r_lo = r_hi;
    hi = 2.0;
    while (hi <= max_scale && (r_hi = radius(hi)) < 1.0) {
      lo = hi;
      r_lo = r_hi;
      hi *= 2.0;
    }
    if (hi > max_scale) {
      s.limit_status = control::GainLimitStatus::kUnbounded;
      s.gain_scale_limit = lo;
      return s;
    }
  }
  lo = internal::RefineCrossing([&](double kappa) { return radius(kappa) - 1.0; }, lo, r_lo - 1.0,
                                hi, r_hi - 1.0, 1e-6);
  s.limit_status = control::GainLimitStatus::kFound;
  s.gain_scale_limit = lo;
  return s;
}

}  // namespace metabeam::digital
