#include "metabeam/control/nyquist.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <random>
#include <stdexcept>

#include "metabeam/control/resonant_bank.h"
#include "metabeam/control/stability.h"
#include "testing/seed_twin.h"
#include "testing/test_plants.h"

namespace metabeam::control {
namespace {

using Complex = std::complex<double>;

// A logarithmic grid in Hz as the data route reads a measurement.
lti::FrequencyGrid NyquistGrid(double start_hz, double stop_hz, int count) {
  return lti::FrequencyGrid::LogarithmicHz(start_hz, stop_hz, count);
}

// The seed twin's loop with the sign rule, unit gains, ζ = 0.1 at f_c.
ControllerBank SeedBank(double fc_hz, double gain = 1.0) {
  const Eigen::VectorXd sign = DefaultSigns(testing::SeedTwin().plant);
  std::vector<ResonantLowPass> laws;
  for (int i = 0; i < sign.size(); ++i) laws.push_back({sign[i], gain, 0.1, lti::kTwoPi * fc_hz});
  return ControllerBank::PerCell(laws);
}

// One cell: a mode behind an electrical high-pass, G(jω) = g0 jω/(jω + ω_h) · ω1²/(ω1² − ω² +
// 2jζω1ω), as a closed form on any grid.
lti::FrequencyResponse HighPassMode(const lti::FrequencyGrid& grid) {
  const double g0 = 0.2, wh = lti::kTwoPi * 2.0, w1 = lti::kTwoPi * 20.0, zeta = 0.01;
  lti::FrequencyResponse g(grid, 1, 1);
  for (int k = 0; k < grid.size(); ++k) {
    const double w = grid[k];
    const Complex s(0.0, w);
    g(k, 0, 0) = g0 * s / (s + wh) * (w1 * w1) / (w1 * w1 - w * w + 2.0 * zeta * w1 * s);
  }
  return g;
}

TEST(NyquistTest, TheLimitOfAnIdealCollocatedPlantIsOneOverTheLargestEigenvalueOfGAtZero) {
  // Negative-imaginary theory (Lanzon & Petersen 2008): with G(0) = g0 I and C(0) = −g I the
  // loop is stable exactly for g < 1/λ_max(G(0)) = 1/g0, and it goes unstable through s = 0.
  const double g0 = 0.107;
  const lti::Plant plant = testing::IdealCollocatedPlant(7, 20, 0.01, g0);
  const ControllerBank bank = ControllerBank::Identical(7, {-1.0, 1.0, 0.1, lti::kTwoPi * 500.0});
  // 7 points per half-power bandwidth of the 1 % modes.
  const lti::FrequencyResponse loop = plant.LoopResponse(NyquistGrid(0.001, 2e4, 6000));
  const NyquistGainLimit limit = FindNyquistGainLimit(loop, bank);
  ASSERT_EQ(limit.status, NyquistLimitStatus::kFound) << limit.message;
  // The first frequency stands for ω = 0: G there differs from G(0) by (ω_0/ω_1)² ≈ 1e-8.
  EXPECT_NEAR(limit.scale_limit * g0, 1.0, 1e-6) << limit.message;
  EXPECT_EQ(limit.crossing_hz, 0.0);
  const NyquistReport below = NyquistStability(loop, bank.WithGainScaled(0.99 / g0));
  ASSERT_TRUE(below.decided) << below.reason;
  EXPECT_TRUE(below.stable) << below.message;
  const NyquistReport above = NyquistStability(loop, bank.WithGainScaled(1.01 / g0));
  ASSERT_TRUE(above.decided) << above.reason;
  EXPECT_FALSE(above.stable);
  // G(0) = g0 I: its seven eigenvalues cross together, seven real poles through s = 0.
  EXPECT_EQ(above.unstable_poles, 7) << above.message;
}

TEST(NyquistTest, ForOneCellTheLimitIsTheClassicGainMargin) {
  // The gain margin 1/|L(jω_180)| at the phase crossover of L = G C, found here by bisection on
  // the closed forms, independently of the loci.
  const ResonantLowPass law{-1.0, 1.0, 0.1, lti::kTwoPi * 150.0};
  auto loop_at = [&](double w) {
    const lti::FrequencyResponse g =
        HighPassMode(lti::FrequencyGrid(Eigen::VectorXd::Constant(1, w)));
    return g(0, 0, 0) * law.EvaluateAt(w);
  };
  // Below the mode the high-pass leads and the low-pass barely lags: Im L changes sign once
  // between 2 Hz and the mode at 20 Hz, where Re L < 0.
  double lo = lti::kTwoPi * 2.0, hi = lti::kTwoPi * 20.0;
  ASSERT_LT(loop_at(lo).imag() * loop_at(hi).imag(), 0.0);
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    ((loop_at(mid).imag() < 0.0) == (loop_at(lo).imag() < 0.0) ? lo : hi) = mid;
  }
  ASSERT_LT(loop_at(lo).real(), 0.0);
  const double margin = -1.0 / loop_at(lo).real();
  const double crossover_hz = lo / lti::kTwoPi;

  const ControllerBank bank = ControllerBank::Identical(1, law);
  const NyquistGainLimit limit =
      FindNyquistGainLimit(HighPassMode(NyquistGrid(0.01, 1e5, 3000)), bank);
  ASSERT_EQ(limit.status, NyquistLimitStatus::kFound) << limit.message;
  EXPECT_NEAR(limit.scale_limit / margin, 1.0, 1e-5) << limit.message;
  EXPECT_NEAR(limit.crossing_hz / crossover_hz, 1.0, 1e-5);
}

TEST(NyquistTest, OnTheSeedTwinTheDataRouteAgreesWithTheEigenvalues) {
  const lti::Plant& plant = testing::SeedTwin().plant;
  const lti::FrequencyResponse loop = plant.LoopResponse(NyquistGrid(0.01, 2e4, 3000));
  for (double fc : {500.0, 250.0, 120.0, 40.0}) {
    const ControllerBank bank = SeedBank(fc);
    const GainLimit eigen = FindGainLimit(plant, bank);
    ASSERT_EQ(eigen.status, GainLimitStatus::kFound) << eigen.message;
    const NyquistGainLimit data = FindNyquistGainLimit(loop, bank);
    ASSERT_EQ(data.status, NyquistLimitStatus::kFound) << "f_c " << fc << ": " << data.message;
    // Within 0.5 % is what a measurement needs; the cubic through the loci gets about 1e-6.
    EXPECT_NEAR(data.scale_limit / eigen.scale_limit, 1.0, 1e-5) << "f_c " << fc;
    // Just past the limit the crossing pole's frequency is where the locus crossed.
    const StabilityReport past =
        AnalyzeStability(plant, bank.WithGainScaled(eigen.scale_limit * (1.0 + 1e-6)));
    EXPECT_NEAR(std::abs(past.poles[0].imag()) / lti::kTwoPi / data.crossing_hz, 1.0, 1e-3)
        << "f_c " << fc;
    for (double fraction : {0.5, 0.98}) {
      const NyquistReport r =
          NyquistStability(loop, bank.WithGainScaled(fraction * eigen.scale_limit));
      EXPECT_TRUE(r.decided && r.stable) << "f_c " << fc << " at " << fraction << ": " << r.message;
    }
    for (double fraction : {1.02, 2.0}) {
      const NyquistReport r =
          NyquistStability(loop, bank.WithGainScaled(fraction * eigen.scale_limit));
      EXPECT_TRUE(r.decided && !r.stable)
          << "f_c " << fc << " at " << fraction << ": " << r.message;
    }
  }
}

TEST(NyquistTest, OnePercentNoiseMovesTheSeedLimitByLessThanOnePercent) {
  const lti::Plant& plant = testing::SeedTwin().plant;
  lti::FrequencyResponse loop = plant.LoopResponse(NyquistGrid(0.01, 2e4, 3000));
  const ControllerBank bank = SeedBank(500.0);
  const double clean = FindNyquistGainLimit(loop, bank).scale_limit;
  std::mt19937 rng(11);
  std::normal_distribution<double> normal;
  for (int k = 0; k < loop.num_frequencies(); ++k)
    for (int j = 0; j < loop.num_inputs(); ++j)
      for (int i = 0; i < loop.num_outputs(); ++i)
        loop(k, i, j) *= Complex(1.0 + 0.01 * normal(rng), 0.01 * normal(rng));
  const NyquistGainLimit noisy = FindNyquistGainLimit(loop, bank);
  ASSERT_EQ(noisy.status, NyquistLimitStatus::kFound) << noisy.message;
  EXPECT_NEAR(noisy.scale_limit / clean, 1.0, 0.01);
}

TEST(NyquistTest, AGridThatCannotDecideSaysWhyInsteadOfAVerdict) {
  const lti::Plant& plant = testing::SeedTwin().plant;
  const ControllerBank bank = SeedBank(500.0);
  const double limit = FindGainLimit(plant, bank).scale_limit;
  // It stops below the controllers' corner: the loop has not rolled off.
  const lti::FrequencyResponse short_grid = plant.LoopResponse(NyquistGrid(0.01, 300.0, 2000));
  const NyquistGainLimit stops = FindNyquistGainLimit(short_grid, bank);
  EXPECT_EQ(stops.status, NyquistLimitStatus::kInsufficientData);
  EXPECT_NE(stops.reason.find("rolled off"), std::string::npos) << stops.reason;
  const NyquistReport verdict = NyquistStability(short_grid, bank.WithGainScaled(0.5 * limit));
  EXPECT_FALSE(verdict.decided);
  EXPECT_FALSE(verdict.stable);
  EXPECT_NE(verdict.reason.find("300"), std::string::npos) << verdict.reason;
  // It starts above the first mode.
  const NyquistGainLimit late =
      FindNyquistGainLimit(plant.LoopResponse(NyquistGrid(30.0, 2e4, 2000)), bank);
  EXPECT_EQ(late.status, NyquistLimitStatus::kInsufficientData);
  EXPECT_NE(late.reason.find("quasi-static"), std::string::npos) << late.reason;
  // Too coarse near the first mode, where the loop goes unstable.
  const NyquistGainLimit coarse =
      FindNyquistGainLimit(plant.LoopResponse(NyquistGrid(0.01, 2e4, 60)), bank);
  EXPECT_EQ(coarse.status, NyquistLimitStatus::kInsufficientData) << coarse.message;
}

TEST(NyquistTest, LoopsThatDoNotFitTheBankOrHoldBadValuesAreRefused) {
  const ControllerBank bank = SeedBank(500.0);
  const lti::FrequencyGrid grid = NyquistGrid(0.01, 2e4, 100);
  EXPECT_THROW(FindNyquistGainLimit(lti::FrequencyResponse(grid, 7, 6), bank),
               std::invalid_argument);
  lti::FrequencyResponse nan = testing::SeedTwin().plant.LoopResponse(grid);
  nan(40, 2, 3) = Complex(std::nan(""), 0.0);
  EXPECT_THROW(NyquistStability(nan, bank), std::invalid_argument);
  const lti::FrequencyResponse from_zero =
      testing::SeedTwin().plant.LoopResponse(lti::FrequencyGrid::LinearHz(0.0, 100.0, 10));
  EXPECT_THROW(NyquistStability(from_zero, bank), std::invalid_argument);
  NyquistOptions options;
  options.tail_loop_gain = 1.0;
  EXPECT_THROW(options.Validate(), std::invalid_argument);
}

TEST(NyquistTest, ZeroGainsAndADeclaredUnstableOpenLoopAreStatusesNotSearches) {
  const lti::FrequencyResponse loop =
      testing::SeedTwin().plant.LoopResponse(NyquistGrid(0.01, 2e4, 200));
  EXPECT_EQ(FindNyquistGainLimit(loop, SeedBank(500.0, 0.0)).status,
            NyquistLimitStatus::kZeroGains);
  NyquistOptions options;
  options.open_loop_unstable_poles = 2;
  EXPECT_EQ(FindNyquistGainLimit(loop, SeedBank(500.0), options).status,
            NyquistLimitStatus::kUnstableAtZero);
  EXPECT_STREQ(ToString(NyquistLimitStatus::kInsufficientData), "insufficient_data");
}

}  // namespace
}  // namespace metabeam::control
