// The measured resonances of a calibration: the peaks of Σ|H|² refined by a one-mode fit, their
// sensor-space shapes, the MAC, and the pairing of model modes with them.

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "metabeam/sysid/calibration.h"
#include "sysid/internal/calibration_internal.h"

namespace metabeam::sysid {

double Mac(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const double ab = a.dot(b), aa = a.squaredNorm(), bb = b.squaredNorm();
  if (!(aa > 0.0 && bb > 0.0)) return 0.0;
  return ab * ab / (aa * bb);
}

namespace {

// ω_r (rad/s) of the one-mode fit over bins a…b (see FindMeasuredPeaks); NaN if it fails.
double ResonanceInWindow(const lti::FrequencyResponse& H, int a, int b, double w0) {
  const int count = b - a + 1, n = H.num_outputs(), m = H.num_inputs();
  // s scaled by w0: s̃ = jω/w0; d(s̃) = s̃² + α₁ s̃ + α₀.
  Eigen::VectorXd weight = Eigen::VectorXd::Ones(count);
  double a0 = 1.0, a1 = 0.0;
  for (int pass = 0; pass < 4; ++pass) {
    // The numerator n₀ + n₁s̃ + n₂s̃² with complex coefficients (the sensor's high-pass turns
    // the residues by a few degrees near the first mode), split into real and imaginary rows:
    // the columns are Re and Im of n₀, n₁, n₂.
    Eigen::MatrixXd basis(2 * count, 6);
    for (int q = 0; q < count; ++q) {
      const double u = H.grid()[a + q] / w0;
      const double wq = weight[q];
      // n₀: (1, 0), (0, 1); s̃ n₁ = ju n₁: (0, u), (−u, 0); s̃² n₂ = −u² n₂: (−u², 0), (0, −u²)
      basis.row(2 * q) << wq, 0.0, 0.0, -u * wq, -u * u * wq, 0.0;
      basis.row(2 * q + 1) << 0.0, wq, u * wq, 0.0, 0.0, -u * u * wq;
    }
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(basis);
    const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(2 * count, 6);
    Eigen::MatrixXd A(2 * count * n * m, 2);
    Eigen::VectorXd rhs(2 * count * n * m);
    int row = 0;
    for (int j = 0; j < m; ++j) {
      for (int i = 0; i < n; ++i) {
        Eigen::MatrixXd block(2 * count, 3);  // columns: H α₀, H s̃ α₁, H s̃² (→ rhs)
        for (int q = 0; q < count; ++q) {
          const double u = H.grid()[a + q] / w0;
          const std::complex<double> h = H(a + q, i, j) * weight[q];
          const std::complex<double> hs = h * std::complex<double>(0.0, u);
          const std::complex<double> hss = -h * u * u;
          block.row(2 * q) << h.real(), hs.real(), hss.real();
          block.row(2 * q + 1) << h.imag(), hs.imag(), hss.imag();
        }
        // Project out the numerator: residual H·d − N, N free in span(basis).
        block -= Q * (Q.transpose() * block);
        // Scale each entry to unit size so that every entry counts.
        const double scale = block.col(2).norm();
        if (!(scale > 0.0)) continue;
        A.block(row, 0, 2 * count, 2) = block.leftCols(2) / scale;
        rhs.segment(row, 2 * count) = -block.col(2) / scale;
        row += 2 * count;
      }
    }
    if (row == 0) return std::numeric_limits<double>::quiet_NaN();
    const Eigen::Vector2d sol = A.topRows(row).colPivHouseholderQr().solve(rhs.head(row));
    a0 = sol[0];
    a1 = sol[1];
    if (!(a0 > 0.0)) return std::numeric_limits<double>::quiet_NaN();
    for (int q = 0; q < count; ++q) {
      const double u = H.grid()[a + q] / w0;
      weight[q] = 1.0 / std::abs(std::complex<double>(a0 - u * u, a1 * u));
    }
    weight /= weight.maxCoeff();
  }
  return w0 * std::sqrt(a0);
}

}  // namespace

std::vector<MeasuredPeak> FindMeasuredPeaks(const lti::FrequencyResponse& measured) {
  const int F = measured.num_frequencies();
  const Eigen::VectorXd f = measured.grid().hz();
  Eigen::VectorXd s(F);
  for (int k = 0; k < F; ++k) s[k] = measured.Matrix(k).cwiseAbs2().sum();
  std::vector<MeasuredPeak> peaks;
  const double span = std::log1p(kCalibrationPeakSpan);
  for (int k = 1; k + 1 < F; ++k) {
    if (!(s[k] >= s[k - 1] && s[k] > s[k + 1])) continue;
    double left = std::numeric_limits<double>::infinity(), right = left;
    bool left_reached = false, right_reached = false;
    for (int q = k - 1; q >= 0; --q) {
      if (std::log(f[k] / f[q]) > span) {
        left_reached = true;
        break;
      }
      left = std::min(left, s[q]);
      if (s[q] > s[k]) break;  // a higher point: not the highest within the span
    }
    for (int q = k + 1; q < F; ++q) {
      if (std::log(f[q] / f[k]) > span) {
        right_reached = true;
        break;
      }
      right = std::min(right, s[q]);
      if (s[q] > s[k]) break;
    }
    if (!left_reached || !right_reached) continue;
    bool highest = true;
    for (int q = k - 1; q >= 0 && std::log(f[k] / f[q]) <= span; --q) highest &= s[q] <= s[k];
    for (int q = k + 1; q < F && std::log(f[q] / f[k]) <= span; ++q) highest &= s[q] < s[k];
    if (!highest) continue;
    if (!(s[k] >= kCalibrationPeakProminence * std::max(left, right))) continue;
    // The resonance of a one-mode model fitted over the bins above half the peak (at least
    // three on each side): every entry H_ij(s) = N_ij(s)/(s² + a₁s + a₀) with its own complex
    // second-order numerator (the mode's residue, a background and its slope) and the
    // denominator shared. Linear least squares in a₀, a₁ once the numerators are projected
    // out, reweighted by 1/|d(s)| of the previous pass (Sanathanan–Koerner) so that the bias
    // of the linearization goes; ω_r = √a₀. The peak of Σ|H_ij|² itself sits off the
    // resonance by up to ~0.5 % where a background adds to the mode on one side.
    int a = k, b = k;
    while (a > 0 && s[a - 1] >= 0.5 * s[k]) --a;
    while (b + 1 < F && s[b + 1] >= 0.5 * s[k]) ++b;
    a = std::max(0, std::min(a, k - 3));
    b = std::min(F - 1, std::max(b, k + 3));
    const double wk = measured.grid()[k];
    const double x = ResonanceInWindow(measured, a, b, wk);
    if (!(x > 0.0) || x < measured.grid()[a] || x > measured.grid()[b]) continue;
    MeasuredPeak peak;
    peak.f_hz = x / (2 * std::numbers::pi);
    const Eigen::MatrixXd im = measured.Matrix(k).imag();
    const Eigen::MatrixXd sym = 0.5 * (im + im.transpose());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(sym);
    Eigen::Index best = 0;
    eig.eigenvalues().cwiseAbs().maxCoeff(&best);
    peak.shape = eig.eigenvectors().col(best);
    peaks.push_back(std::move(peak));
  }
  return peaks;
}

std::vector<ModePair> PairModes(const beam::Twin& twin, const std::vector<MeasuredPeak>& peaks,
                                std::pair<double, double> band_hz) {
  const int n = twin.spec.num_cells();
  std::vector<bool> used(peaks.size(), false);
  std::vector<ModePair> pairs;
  const double span = std::log1p(kPairSpan);
  for (int r = 0; r < twin.frequencies_hz.size(); ++r) {
    const double fr = twin.frequencies_hz(r);
    if (fr < band_hz.first || fr > band_hz.second) continue;
    const Eigen::VectorXd shape = twin.mechanical.c().topRows(n).col(r);
    int best = -1;
    double best_distance = span, best_mac = 0.0;
    for (size_t q = 0; q < peaks.size(); ++q) {
      if (used[q]) continue;
      const double distance = std::abs(std::log(peaks[q].f_hz / fr));
      const double mac = Mac(shape, peaks[q].shape);
      if (distance <= best_distance && mac >= kPairMac) {
        best = static_cast<int>(q);
        best_distance = distance;
        best_mac = mac;
      }
    }
    if (best < 0) continue;
    used[best] = true;
    pairs.push_back({r + 1, best, fr, peaks[best].f_hz, best_mac});
  }
  return pairs;
}

}  // namespace metabeam::sysid
