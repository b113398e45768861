#include "metabeam/lti/pole_modes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <vector>

#include "metabeam/lti/frequency_grid.h"

namespace metabeam::lti {
namespace {

// |p|/2π and −Re p/|p| of O(100) numbers: a few ulps.
constexpr double kPoleRoundOff = 1e-12;

TEST(PoleModesTest, ListsEachPairOnceAndEachRealPoleByFrequency) {
  Eigen::VectorXcd poles(5);
  poles << std::complex<double>(-2.0, 200.0), std::complex<double>(-2.0, -200.0),
      std::complex<double>(-50.0, 0.0), std::complex<double>(-1.0, 10.0),
      std::complex<double>(-1.0, -10.0);
  const std::vector<PoleMode> modes = PolesAsModes(poles);
  ASSERT_EQ(modes.size(), 3u);
  EXPECT_NEAR(modes[0].f_hz, std::abs(poles(3)) / kTwoPi, kPoleRoundOff);
  EXPECT_TRUE(modes[0].oscillatory);
  EXPECT_NEAR(modes[1].f_hz, 50.0 / kTwoPi, kPoleRoundOff);
  EXPECT_FALSE(modes[1].oscillatory);
  EXPECT_STREQ(modes[1].kind(), "real");
  EXPECT_DOUBLE_EQ(modes[1].zeta, 1.0);
  EXPECT_NEAR(modes[2].zeta, 2.0 / std::abs(poles(0)), kPoleRoundOff);
  EXPECT_STREQ(modes[2].kind(), "pair");
}

TEST(PoleModesTest, RoundOffImaginaryPartsAreRealPolesAndUnstableOnesHaveNegativeDamping) {
  Eigen::VectorXcd poles(3);
  // An eigensolver's real pole, with an imaginary part of round-off size.
  poles << std::complex<double>(-30.0, 30.0 * 1e-15), std::complex<double>(5.0, 0.0),
      std::complex<double>(0.0, 0.0);
  const std::vector<PoleMode> modes = PolesAsModes(poles);
  ASSERT_EQ(modes.size(), 3u);
  EXPECT_EQ(modes[0].f_hz, 0.0);  // the integrator
  EXPECT_EQ(modes[0].zeta, 0.0);
  EXPECT_FALSE(modes[1].oscillatory);
  EXPECT_DOUBLE_EQ(modes[1].zeta, -1.0);  // 5 rad/s, unstable
  EXPECT_FALSE(modes[2].oscillatory);
  EXPECT_DOUBLE_EQ(modes[2].zeta, 1.0);
}

TEST(PoleModesTest, AHeavilyDampedPairIsStillAPair) {
  // ζ = 1 − 1e-9: Im p = ω_n sqrt(1 − ζ²) ≈ 4.5e-5 ω_n, far above the tolerance.
  const double wn = 100.0, zeta = 1.0 - 1e-9;
  Eigen::VectorXcd poles(2);
  poles << std::complex<double>(-zeta * wn, wn * std::sqrt(1 - zeta * zeta)),
      std::complex<double>(-zeta * wn, -wn * std::sqrt(1 - zeta * zeta));
  const std::vector<PoleMode> modes = PolesAsModes(poles);
  ASSERT_EQ(modes.size(), 1u);
  EXPECT_TRUE(modes[0].oscillatory);
}

}  // namespace
}  // namespace metabeam::lti
