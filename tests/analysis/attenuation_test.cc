#include "metabeam/analysis/attenuation.h"

#include <gtest/gtest.h>

namespace metabeam::analysis {
namespace {

// A log10 of exactly representable ratios: a few ulps of the dB value.
constexpr double kLogRoundOff = 1e-13;
// Grid frequencies pass through 2π and back; the trapezoid sums 36 terms.
constexpr double kGridRoundOff = 1e-9;

TEST(AttenuationTest, IsTwentyLogOfTheMagnitudeRatio) {
  Eigen::VectorXcd ol(2), cl(2);
  ol << std::complex<double>(0.0, 2.0), 1.0;
  cl << 0.2, std::complex<double>(-3.0, 4.0);
  const Eigen::VectorXd a = AttenuationDb(ol, cl);
  EXPECT_NEAR(a[0], -20.0, kLogRoundOff);
  EXPECT_NEAR(a[1], 20.0 * std::log10(5.0), kLogRoundOff);
  EXPECT_THROW(AttenuationDb(ol, Eigen::VectorXcd::Zero(3)), std::invalid_argument);
  EXPECT_THROW(AttenuationDb(Eigen::VectorXcd::Zero(2), cl), std::runtime_error);
}

TEST(AttenuationTest, SummaryFindsTheDepthAndTheTrapezoidalMean) {
  // A(f) = −5 + |f − 100|/10 on a 1 Hz grid: deepest −5 dB at 100 Hz. The band
  // [0.895, 1.255]·f_c holds the grid points 90…125 Hz, over which the trapezoidal mean of this
  // piecewise-linear curve (kink on a grid point) is exact.
  const lti::FrequencyGrid grid = lti::FrequencyGrid::LinearHz(0.0, 200.0, 201);
  Eigen::VectorXd a(201);
  for (int k = 0; k <= 200; ++k) a[k] = -5.0 + std::abs(k - 100.0) / 10.0;
  const AttenuationSummary s = SummarizeAttenuation(grid, a, 100.0, 0.85, 1.3, 0.895, 1.255);
  EXPECT_NEAR(s.depth_db, -5.0, kLogRoundOff);
  EXPECT_NEAR(s.f_depth_hz, 100.0, kGridRoundOff);
  // ∫ over [90,100] of (−5 + (100−f)/10) = −45; over [100,125] = −125 + 31.25 = −93.75.
  EXPECT_NEAR(s.mean_db, (-45.0 - 93.75) / 35.0, kGridRoundOff);
  EXPECT_EQ(s.points_in_band, 36);
  EXPECT_THROW(SummarizeAttenuation(grid, a, 1000.0), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::analysis
