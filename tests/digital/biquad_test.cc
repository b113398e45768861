#include "metabeam/digital/biquad.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "testing/seed_rate.h"
#include "testing/tolerances.h"

namespace metabeam::digital {
namespace {

using testing::kSeedFsHz;
// Unit round-off of a double (2^−52, rounded up).
constexpr double kEpsilon = 2.2e-16;
// Operations between a coefficient's rounding and the response: a factor for the few of them.
constexpr double kOperationsFactor = 16.0;
// Plain Tustin at 300 Hz against the continuous law at the bilinear frequency: the 500 Hz
// poles sit at |A(e^{jωT})| ~ 1e-2, so the coefficients' round-off is amplified ~1e2.
constexpr double kBilinearMapTol = 1e-11;
// Without prewarping the response at ω_c misses by the frequency warping (~1 % at 500 Hz),
// far more than this.
constexpr double kWarpingVisible = 1e-3;
// The ZOH step response over 400 samples against the closed form: round-off of Φ, Γ and of the
// recursion (poles at |z| ≈ 0.96), a few hundred ulps of the gain.
constexpr double kZohStepTol = 1e-12;
// Matched poles e^{pT} and the DC gain: a handful of roundings of exp and the coefficients.
constexpr double kMatchedTol = testing::kRoundOff;
// 32-bit words: the analysed output-error bound stays far below a millivolt.
constexpr double kThirtyTwoBitBound = 1e-3;
// Steps of 1/64 move the 40 Hz poles by more than a hundredth (they crowd z = 1).
constexpr double kCoarsePoleShift = 1e-2;

control::ResonantLowPass Law(double fc_hz, double zeta = 0.1, double gain = 8.0) {
  return {-1.0, gain, zeta, 2 * std::numbers::pi * fc_hz};
}

std::complex<double> Continuous(const control::ResonantLowPass& l, std::complex<double> s) {
  return l.Evaluate(s);
}

TEST(BiquadTest, TustinWithPrewarpIsExactAtTheTargetAndBilinearElsewhere) {
  for (double fc : {40.0, 500.0, 2500.0}) {
    const control::ResonantLowPass law = Law(fc);
    const Biquad c = Discretize(law, kSeedFsHz);
    const double wc = law.omega_c;
    const std::complex<double> at = c.Response(wc, kSeedFsHz), want = Continuous(law, {0.0, wc});
    // Exact up to the rounding of a1 and a2 relative to |A(e^{jω_cT})|, which is small when the
    // poles crowd z = 1 (low f_c): eps (1 + |a1| + |a2|)/|A|, with a factor 16 for the few
    // operations.
    const std::complex<double> zi = std::exp(std::complex<double>(0.0, -wc / kSeedFsHz));
    const double A = std::abs(1.0 + c.a1 * zi + c.a2 * zi * zi);
    const double tolerance =
        kOperationsFactor * kEpsilon * (1 + std::abs(c.a1) + std::abs(c.a2)) / A;
    EXPECT_LT(std::abs(at - want), tolerance * std::abs(want)) << fc;
    const double K = wc / std::tan(wc / (2 * kSeedFsHz));
    for (double f : {1.0, 0.3 * fc, std::min(2.0 * fc, 0.4 * kSeedFsHz), 4000.0}) {
      const double w = 2 * std::numbers::pi * f;
      const std::complex<double> s(0.0, K * std::tan(w / (2 * kSeedFsHz)));  // the bilinear map
      const std::complex<double> zf = std::exp(std::complex<double>(0.0, -w / kSeedFsHz));
      const double Af = std::abs(1.0 + c.a1 * zf + c.a2 * zf * zf);
      EXPECT_LT(std::abs(c.Response(w, kSeedFsHz) - Continuous(law, s)),
                kOperationsFactor * kEpsilon * (4 + std::abs(c.a1) + std::abs(c.a2)) / Af *
                    std::abs(Continuous(law, s)))
          << fc << " " << f;
    }
  }
}

TEST(BiquadTest, PlainTustinUsesTwoOverT) {
  const control::ResonantLowPass law = Law(500.0);
  const Biquad c = Discretize(law, kSeedFsHz, Discretization::kTustin);
  const double w = 2 * std::numbers::pi * 300.0;
  const std::complex<double> s(0.0, 2 * kSeedFsHz * std::tan(w / (2 * kSeedFsHz)));
  EXPECT_LT(std::abs(c.Response(w, kSeedFsHz) - Continuous(law, s)),
            kBilinearMapTol * std::abs(Continuous(law, s)));
  // Without prewarping the response at ω_c is not exact.
  EXPECT_GT(std::abs(c.Response(law.omega_c, kSeedFsHz) - Continuous(law, {0.0, law.omega_c})),
            kWarpingVisible);
}

TEST(BiquadTest, ZohStepResponseEqualsTheContinuousOneAtTheSamples) {
  const control::ResonantLowPass law = Law(300.0, 0.2, 3.0);
  BiquadDouble f(Discretize(law, kSeedFsHz, Discretization::kZoh));
  const double w = law.omega_c, z = law.zeta, wd = w * std::sqrt(1 - z * z);
  const double k = law.sign * law.gain;
  for (int n = 0; n < 400; ++n) {
    const double t = n / kSeedFsHz;
    const double exact =
        k * (1 - std::exp(-z * w * t) *
                     (std::cos(wd * t) + z / std::sqrt(1 - z * z) * std::sin(wd * t)));
    EXPECT_NEAR(f.Step(1.0), exact, kZohStepTol * std::abs(k)) << n;
  }
}

TEST(BiquadTest, MatchedMapsThePolesAndKeepsTheDcGain) {
  const control::ResonantLowPass law = Law(500.0, 0.1, 2.0);
  const Biquad c = Discretize(law, kSeedFsHz, Discretization::kMatched);
  EXPECT_NEAR(std::abs(c.Response(0.0, kSeedFsHz) - (-2.0)), 0.0, kMatchedTol);
  const std::complex<double> p(-0.1 * law.omega_c, law.omega_c * std::sqrt(1 - 0.01));
  const auto [p1, p2] = c.Poles();
  EXPECT_LT(
      std::min(std::abs(p1 - std::exp(p / kSeedFsHz)), std::abs(p2 - std::exp(p / kSeedFsHz))),
      kMatchedTol);
  EXPECT_EQ(DiscretizationFromString(ToString(Discretization::kMatched)), Discretization::kMatched);
  EXPECT_THROW(DiscretizationFromString("bilinear"), std::invalid_argument);
}

// |y_fixed − y_double| over a random input with |x| <= 1, and the analysed bound.
std::pair<double, double> FixedPointError(const Biquad& c, const FixedPointSpec& spec) {
  BiquadDouble d(c);
  BiquadFixed q(c, spec);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double worst = 0.0;
  for (int n = 0; n < 50000; ++n) {
    const double x = u(rng);
    worst = std::max(worst, std::abs(q.Step(x) - d.Step(x)));
  }
  EXPECT_EQ(q.saturations(), 0);
  return {worst, q.report().output_error_bound};
}

TEST(BiquadTest, ThirtyTwoBitFixedPointStaysWithinTheAnalysedBound) {
  for (double fc : {40.0, 500.0}) {
    const Biquad c = Discretize(Law(fc, 0.1, 0.5), kSeedFsHz);
    for (Rounding r : {Rounding::kNearest, Rounding::kTruncate}) {
      FixedPointSpec spec;
      spec.rounding = r;
      const auto [worst, bound] = FixedPointError(c, spec);
      EXPECT_LE(worst, bound) << fc;
      EXPECT_LT(bound, kThirtyTwoBitBound) << fc;
      EXPECT_GT(worst, 0.0) << fc;
    }
  }
}

TEST(BiquadTest, FewerCoefficientBitsDisplaceThePolesMore) {
  // Low f_c puts the poles near z = 1, where they are most sensitive (docs/theory.md §7).
  const Biquad c = Discretize(Law(40.0), kSeedFsHz);
  double previous = -1.0;
  for (int fraction : {29, 22, 16, 12}) {
    FixedPointSpec spec;
    spec.coefficients = {fraction + 3, fraction};
    const QuantizationReport r = AnalyzeQuantization(c, spec);
    EXPECT_GT(r.pole_displacement, previous) << fraction;
    EXPECT_LE(r.max_coefficient_error, std::ldexp(1.0, -fraction - 1) * (1 + testing::kRoundOff));
    previous = r.pole_displacement;
  }
  FixedPointSpec coarse;
  coarse.coefficients = {9, 6};  // steps of 1/64: the 40 Hz poles do not survive
  EXPECT_GT(AnalyzeQuantization(c, coarse).pole_displacement, kCoarsePoleShift);
}

TEST(BiquadTest, SaturationIsCountedAndErrorsNameTheProblem) {
  const Biquad c = Discretize(Law(500.0), kSeedFsHz);
  BiquadFixed q(c, FixedPointSpec{});
  for (int n = 0; n < 100; ++n) q.Step(100.0);  // the signal format holds ±16
  EXPECT_GT(q.saturations(), 0);
  EXPECT_THROW(Discretize(Law(500.0), 0.0), std::invalid_argument);
  EXPECT_THROW(Discretize(Law(6000.0), kSeedFsHz), std::invalid_argument);
  FixedPointSpec bad;
  bad.coefficients = {16, 16};
  EXPECT_THROW(AnalyzeQuantization(c, bad), std::invalid_argument);
  FixedPointSpec tight;
  tight.coefficients = {8, 7};  // |a1| ≈ 1.9 does not fit in [-1, 1)
  EXPECT_THROW(AnalyzeQuantization(c, tight), std::invalid_argument);
}

TEST(BiquadTest, SixtyFourBitAndOneHundredTwentyEightBitArithmeticAgree) {
  // The same coefficients and signal fraction in a 32-bit signal word (64-bit accumulators)
  // and a 48-bit one (accumulators that need 128 bits): without saturation every output and
  // state must be the same integer, for both rounding modes.
  const Biquad c = Discretize(Law(500.0), 10000.0);
  for (Rounding rounding : {Rounding::kNearest, Rounding::kTruncate}) {
    FixedPointSpec narrow_spec, wide_spec;
    narrow_spec.rounding = wide_spec.rounding = rounding;
    wide_spec.signals = {48, 27};
    BiquadFixed narrow(c, narrow_spec), wide(c, wide_spec);
    ASSERT_TRUE(narrow.narrow());
    ASSERT_FALSE(wide.narrow());
    uint64_t state = 12345;
    for (int k = 0; k < 20000; ++k) {
      state = state * 6364136223846793005ULL + 1442695040888963407ULL;
      const int64_t x = static_cast<int64_t>(state >> 40) - (int64_t{1} << 23);  // ±0.06 V
      ASSERT_EQ(narrow.StepInteger(x), wide.StepInteger(x)) << "sample " << k;
    }
    EXPECT_EQ(narrow.saturations(), 0);
    EXPECT_EQ(wide.saturations(), 0);
  }
}

}  // namespace
}  // namespace metabeam::digital
