#include "metabeam/sysid/welch.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "metabeam/digital/excitation.h"
#include "testing/errors.h"
#include "testing/seed_rate.h"

namespace metabeam::sysid {
namespace {

using testing::kSeedFsHz;
constexpr double kPi = std::numbers::pi;
// The brief's bound on |H| where γ² > 0.99, and the phase error of the same relative size:
// ln(10^{0.1/20}) = 0.0115 rad (0.66°).
constexpr double kMagnitudeToleranceDb = 0.1;
constexpr double kPhaseToleranceRad = 0.011513;
// Periodic, noise-free records: only the rounding of the FFTs and the filter recursion remains.
constexpr double kExactTolerance = 1e-9;
// Ratios of the same sums (γ² of a noise-free record, a pure gain): a few ulps per product,
// summed over a few thousand terms.
constexpr double kRoundingTolerance = 1e-12;
// Bins whose estimated γ² crosses the 0.99 gate differ from the exact count only near the
// threshold: within 2 % of ~2000 bins.
constexpr double kGateCountFraction = 0.02;
// The peak of |H| lies within a few 1.22 Hz bins of the 800 Hz resonance.
constexpr double kPeakHz = 5.0;
// The integral of the PSD is the record's variance: σ² within 2 % (the sample variance of
// 2·10⁵ samples is within 0.3 %, the window weighting adds the rest).
constexpr double kVarianceFraction = 0.02;

// y[n] = b0 x[n] + b1 x[n−1] + b2 x[n−2] − a1 y[n−1] − a2 y[n−2], from rest.
struct DifferenceEquation {
  double b0, b1, b2, a1, a2;

  std::vector<double> Filter(const std::vector<double>& x) const {
    std::vector<double> y(x.size());
    double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
    for (std::size_t n = 0; n < x.size(); ++n) {
      y[n] = b0 * x[n] + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
      x2 = x1;
      x1 = x[n];
      y2 = y1;
      y1 = y[n];
    }
    return y;
  }
  // H(e^{jωT}) at f Hz.
  std::complex<double> Response(double f_hz) const {
    const std::complex<double> zi = std::polar(1.0, -2 * kPi * f_hz / kSeedFsHz);
    return (b0 + b1 * zi + b2 * zi * zi) / (1.0 + a1 * zi + a2 * zi * zi);
  }
};

// A lightly damped resonance: poles at 800 Hz with ζ = 0.03 (r = e^{−ζω₀T}), unit DC gain.
DifferenceEquation Resonator(double b1 = 0.0, double b2 = 0.0) {
  const double w0T = 2 * kPi * 800.0 / kSeedFsHz, r = std::exp(-0.03 * w0T);
  const double a1 = -2 * r * std::cos(w0T), a2 = r * r;
  const double b0 = (1 + a1 + a2) - b1 - b2;
  return {b0, b1, b2, a1, a2};
}

std::vector<double> White(std::size_t n, uint64_t seed, double sigma = 1.0) {
  digital::GaussianNoise g(seed);
  std::vector<double> x(n);
  for (double& v : x) v = sigma * g.Next();
  return x;
}

std::vector<double> Tail(const std::vector<double>& x, std::size_t from) {
  return {x.begin() + static_cast<std::ptrdiff_t>(from), x.end()};
}

double Db(double ratio) { return 20 * std::log10(ratio); }

TEST(WelchTest, H1OfANoisyLightlyDampedBiquadIsExactToATenthOfADbWhereCoherent) {
  // 2²² samples (7 min at 10 kHz) give M = 1023 segments. The H1 error in magnitude (relative)
  // and in phase (rad) has the standard deviation √((1 − γ²)/(2 M γ²)) (Bendat & Piersol,
  // eq. 9.90): 0.0023 = 0.02 dB at γ² = 0.99, so 0.1 dB is five of them. The window's bias at
  // the resonance (half-bandwidth 24 Hz, bins of 1.2 Hz) is below 0.01 dB.
  const std::size_t n = std::size_t{1} << 22;
  const DifferenceEquation h = Resonator();
  const std::vector<double> d = White(n, 11);
  std::vector<double> y = h.Filter(d);
  // White output noise: γ² falls below 0.99 above about 2 kHz, where |H| < 0.22.
  constexpr double kNoise = 0.022;
  const std::vector<double> noise = White(n, 12, kNoise);
  for (std::size_t k = 0; k < n; ++k) y[k] += noise[k];

  const FrfEstimate e = EstimateH1(d, {&y}, kSeedFsHz);
  ASSERT_EQ(e.segments, 1023);
  ASSERT_EQ(e.H.rows(), 4097);
  int coherent = 0;
  double worst_db = 0.0, worst_rad = 0.0;
  for (Eigen::Index k = 0; k < e.H.rows(); ++k) {
    EXPECT_GE(e.coherence(k, 0), 0.0);
    EXPECT_LE(e.coherence(k, 0), 1.0);
    if (e.coherence(k, 0) <= 0.99) continue;
    ++coherent;
    const std::complex<double> exact = h.Response(e.f_hz(k));
    worst_db = std::max(worst_db, std::abs(Db(std::abs(e.H(k, 0)) / std::abs(exact))));
    worst_rad = std::max(worst_rad, std::abs(std::arg(e.H(k, 0) / exact)));
  }
  EXPECT_LT(worst_db, kMagnitudeToleranceDb);
  EXPECT_LT(worst_rad, kPhaseToleranceRad);
  // The gate passes the bins where the exact γ² = |H|² / (|H|² + σ_e²) exceeds 0.99 (up to
  // about 2 kHz), up to the few near the threshold that the estimate moves across it.
  int expected = 0;
  for (Eigen::Index k = 0; k < e.H.rows(); ++k) {
    const double h2 = std::norm(h.Response(e.f_hz(k)));
    expected += h2 / (h2 + kNoise * kNoise) > 0.99;
  }
  EXPECT_GT(expected, 1000);
  EXPECT_LT(expected, 3000);
  EXPECT_NEAR(coherent, expected, kGateCountFraction * expected);
  // The resonance is resolved: the estimate peaks near 800 Hz at about 1/(2ζ).
  Eigen::Index peak = 0;
  e.H.col(0).cwiseAbs().maxCoeff(&peak);
  EXPECT_NEAR(e.f_hz(peak), 800.0, kPeakHz);
}

TEST(WelchTest, PeriodicNoiseFreeInputGivesTheExactResponseOnTheExcitedLines) {
  digital::ExcitationSpec spec;
  spec.kind = digital::ExcitationKind::kMultisine;
  spec.multisine_period = 8192;
  spec.duration_s = 6 * 8192 / kSeedFsHz;
  const DifferenceEquation h = Resonator(0.1, -0.05);
  const std::vector<double> d = digital::GenerateExcitation(spec, kSeedFsHz);
  ASSERT_EQ(d.size(), 6u * 8192u);
  // The first period holds the transient (r^8192 ≈ e^{−123} after it).
  const std::vector<double> y = Tail(h.Filter(d), 8192), ref = Tail(d, 8192);
  const FrfEstimate e = EstimateH1(ref, {&y}, kSeedFsHz, {8192, 0.0, Window::kRectangular});
  EXPECT_EQ(e.segments, 5);
  for (int k : digital::MultisineLines(spec, kSeedFsHz)) {
    const std::complex<double> exact = h.Response(e.f_hz(k));
    EXPECT_LT(std::abs(e.H(k, 0) - exact), kExactTolerance * std::abs(exact)) << k;
    EXPECT_NEAR(e.coherence(k, 0), 1.0, kRoundingTolerance) << k;
  }
}

TEST(WelchTest, CoherenceIsOneForAPureGainAndFollowsTheSignalToNoiseRatio) {
  const std::size_t n = std::size_t{1} << 20;
  const std::vector<double> d = White(n, 21);
  constexpr double kGain = 2.5;
  std::vector<double> gained(n);
  for (std::size_t k = 0; k < n; ++k) gained[k] = kGain * d[k];
  const FrfEstimate exact = EstimateH1(d, {&gained}, kSeedFsHz);
  for (Eigen::Index k = 0; k < exact.H.rows(); ++k) {
    ASSERT_NEAR(exact.coherence(k, 0), 1.0, kRoundingTolerance) << k;
    ASSERT_LT(std::abs(exact.H(k, 0) - kGain), kRoundingTolerance * kGain) << k;
  }
  // y = g d + e with white e: γ² = g² σ_d² / (g² σ_d² + σ_e²) in every bin. With M = 255
  // segments the estimate's bias is (1 − γ²)²/M ≤ 1e-3 and its standard deviation per bin
  // √2 γ (1 − γ²)/√M ≤ 0.045; the mean over 4095 bins (about 2700 independent with the Hann
  // overlap) is within 1e-3 of γ², and the tolerance five times that.
  constexpr double kMeanTolerance = 5e-3;
  for (double gamma2 : {0.8, 0.5}) {
    const double sigma_e = kGain * std::sqrt(1 / gamma2 - 1);
    const std::vector<double> e = White(n, 22, sigma_e);
    std::vector<double> y(n);
    for (std::size_t k = 0; k < n; ++k) y[k] = kGain * d[k] + e[k];
    const FrfEstimate est = EstimateH1(d, {&y}, kSeedFsHz);
    EXPECT_EQ(est.segments, 255);
    const Eigen::Index bins = est.coherence.rows();
    const double mean = est.coherence.col(0).segment(1, bins - 2).mean();
    EXPECT_NEAR(mean, gamma2, kMeanTolerance);
    // H1 stays unbiased by the output noise.
    // (its per-bin relative error is √((1 − γ²)/(2Mγ²)) ≤ 0.044, averaged over the bins).
    EXPECT_NEAR(est.H.col(0).segment(1, bins - 2).real().mean(), kGain, kMeanTolerance * kGain);
    // And the output PSD is signal plus noise: (g² + σ_e²) 2/f_s one-sided (to 1 %: each bin
    // is within 1/√M = 6 % and 4095 bins are averaged).
    EXPECT_NEAR(est.output_psd.col(0).segment(1, bins - 2).mean(),
                (kGain * kGain + sigma_e * sigma_e) * 2 / kSeedFsHz,
                0.01 * (kGain * kGain + sigma_e * sigma_e) * 2 / kSeedFsHz);
  }
}

TEST(WelchTest, ReferencePsdIntegratesToTheWindowedPowerAndToTheVarianceOfWhiteNoise) {
  const std::size_t n = 200'000;
  constexpr double kSigma = 0.7;
  const std::vector<double> d = White(n, 31, kSigma);
  for (Window window : {Window::kHann, Window::kRectangular}) {
    WelchOptions o;
    o.window = window;
    o.segment_length = 4096;
    const FrfEstimate e = EstimateH1(d, std::span<const std::span<const double>>{}, kSeedFsHz, o);
    EXPECT_EQ(e.H.cols(), 0);
    const double df = kSeedFsHz / o.segment_length;
    const double integral = e.reference_psd.sum() * df;
    // Parseval, exactly: Σ_k S_dd Δf = (1/M) Σ_m Σ_n w² d² / Σ w².
    const std::size_t L = static_cast<std::size_t>(o.segment_length);
    const std::size_t hop = static_cast<std::size_t>(o.hop());
    double windowed = 0.0, power = 0.0;
    for (std::size_t i = 0; i < L; ++i) {
      const double w =
          window == Window::kHann
              ? 0.5 * (1 - std::cos(2 * kPi * static_cast<double>(i) / static_cast<double>(L)))
              : 1.0;
      power += w * w;
      for (int m = 0; m < e.segments; ++m) {
        const double x = d[static_cast<std::size_t>(m) * hop + i];
        windowed += w * w * x * x;
      }
    }
    EXPECT_NEAR(integral, windowed / power / e.segments, kRoundingTolerance * integral)
        << ToString(window);
    EXPECT_NEAR(integral, kSigma * kSigma, kVarianceFraction * kSigma * kSigma) << ToString(window);
    EXPECT_EQ(e.f_hz(1), df);
    EXPECT_EQ(e.f_hz(e.f_hz.size() - 1), kSeedFsHz / 2);
  }
}

TEST(WelchTest, TransmissibilityOfTwoFilteredOutputsIsTheRatioOfTheirResponses) {
  digital::ExcitationSpec spec;
  spec.kind = digital::ExcitationKind::kMultisine;
  spec.multisine_period = 4096;
  spec.f_lo_hz = 50.0;
  spec.f_hi_hz = 3000.0;
  spec.duration_s = 5 * 4096 / kSeedFsHz;
  const std::vector<double> d = digital::GenerateExcitation(spec, kSeedFsHz);
  const DifferenceEquation fir{0.5, 0.3, -0.2, 0.0, 0.0}, resonator = Resonator(0.2, 0.1);
  const std::vector<double> ref = Tail(d, 4096), y1 = Tail(fir.Filter(d), 4096),
                            y2 = Tail(resonator.Filter(d), 4096);
  const FrfEstimate e = EstimateH1(ref, {&y1, &y2}, kSeedFsHz, {4096, 0.0, Window::kRectangular});
  const TransmissibilityEstimate t = EstimateTransmissibility(e, 1, 0);
  ASSERT_EQ(t.T.size(), e.H.rows());
  for (int k : digital::MultisineLines(spec, kSeedFsHz)) {
    const std::complex<double> exact = resonator.Response(e.f_hz(k)) / fir.Response(e.f_hz(k));
    EXPECT_LT(std::abs(t.T(k) - exact), kExactTolerance * std::abs(exact)) << k;
    EXPECT_NEAR(t.coherence(k), 1.0, kRoundingTolerance) << k;
  }
  for (Eigen::Index k = 0; k < e.H.rows(); ++k) {
    EXPECT_EQ(t.coherence(k), std::min(e.coherence(k, 0), e.coherence(k, 1)));
    EXPECT_EQ(t.f_hz(k), e.f_hz(k));
  }
  // The identity: an output against itself.
  const TransmissibilityEstimate self = EstimateTransmissibility(e, 0, 0);
  for (int k : digital::MultisineLines(spec, kSeedFsHz))
    EXPECT_LT(std::abs(self.T(k) - 1.0), kRoundingTolerance);
}

TEST(WelchTest, SegmentsFollowTheHopAndTheOverloadsAgree) {
  const std::vector<double> d = White(20'000, 41), y = White(20'000, 42);
  WelchOptions o;
  o.segment_length = 1024;
  EXPECT_EQ(o.hop(), 512);
  EXPECT_EQ(EstimateH1(d, {&y}, kSeedFsHz, o).segments, 1 + (20'000 - 1024) / 512);
  o.overlap = 0.3;  // round(307.2) = 307 shared, hop 717
  EXPECT_EQ(o.hop(), 717);
  const FrfEstimate a = EstimateH1(d, {&y}, kSeedFsHz, o);
  EXPECT_EQ(a.segments, 27);
  const std::vector<std::span<const double>> views = {y};
  const FrfEstimate b =
      EstimateH1(d, std::span<const std::span<const double>>(views), kSeedFsHz, o);
  const std::vector<std::vector<double>> held = {y};
  const FrfEstimate c =
      EstimateH1(d, std::vector<std::span<const double>>(held.begin(), held.end()), kSeedFsHz, o);
  EXPECT_EQ(a.H, b.H);
  EXPECT_EQ(a.H, c.H);
  EXPECT_EQ(a.coherence, c.coherence);
  EXPECT_EQ(a.reference_psd, c.reference_psd);
  // A zero reference carries no information: H and γ² are 0, not NaN.
  const std::vector<double> zero(20'000, 0.0);
  const FrfEstimate z = EstimateH1(zero, {&y}, kSeedFsHz, o);
  EXPECT_EQ(z.H.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(z.coherence.maxCoeff(), 0.0);
  EXPECT_EQ(EstimateTransmissibility(z, 0, 0).coherence.maxCoeff(), 0.0);
  EXPECT_EQ(WindowFromString(ToString(Window::kRectangular)), Window::kRectangular);
  EXPECT_EQ(WindowFromString("hann"), Window::kHann);
}

using testing::InvalidArgumentMessage;

TEST(WelchTest, ErrorsNameTheField) {
  const std::vector<double> d = White(10'000, 51), y = White(10'000, 52), shorter(9'999, 0.0);
  std::vector<double> bad = y;
  bad[5] = std::numeric_limits<double>::quiet_NaN();
  auto expect = [](const std::function<void()>& call, const std::string& text) {
    const std::string m = InvalidArgumentMessage(call);
    EXPECT_NE(m.find(text), std::string::npos) << "wanted \"" << text << "\" in: " << m;
  };
  WelchOptions small;
  small.segment_length = 1024;
  expect([&] { EstimateH1(d, {&y, &shorter}, kSeedFsHz, small); }, "outputs[1] has 9999 samples");
  const std::vector<double> brief(8000, 1.0);
  expect([&] { EstimateH1(brief, {&brief}, kSeedFsHz); },
         "the reference has 8000 samples, fewer than one segment (options.segment_length = 8192)");
  expect([&] { EstimateH1(d, {&y}, 0.0, small); }, "fs_hz must be > 0; got 0");
  expect([&] { EstimateH1(d, {&bad}, kSeedFsHz, small); }, "outputs[0][5] is not finite");
  expect([&] { EstimateH1(bad, {&y}, kSeedFsHz, small); }, "reference[5] is not finite");
  expect([&] { EstimateH1(d, {nullptr}, kSeedFsHz, small); }, "outputs[0] is null");
  expect(
      [&] {
        EstimateH1(d, {&y}, kSeedFsHz, {4, 0.5, Window::kHann});
      },
      "segment_length must be >= 8; got 4");
  expect(
      [&] {
        EstimateH1(d, {&y}, kSeedFsHz, {1024, 1.0, Window::kHann});
      },
      "overlap must lie in [0, 1); got 1");
  expect([&] { EstimateH1(d, {&y}, kSeedFsHz, {1024, -0.1, Window::kHann}); }, "got -0.1");
  expect([&] { WelchOptions{8, 0.99, Window::kHann}.Validate(); }, "hop of 0");
  const FrfEstimate e = EstimateH1(d, {&y}, kSeedFsHz, small);
  expect([&] { EstimateTransmissibility(e, 1, 0); }, "output must lie in [0, 1); got 1");
  expect([&] { EstimateTransmissibility(e, 0, -1); }, "reference_output must lie in [0, 1)");
  expect([] { WindowFromString("hamming"); }, "\"hann\"");
}

}  // namespace
}  // namespace metabeam::sysid
