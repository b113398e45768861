#include "metabeam/analysis/bandgap.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "testing/tolerances.h"

namespace metabeam::analysis {
namespace {

// A V-shaped attenuation, −20 dB at 500 Hz, rising 0.2 dB/Hz below and 0.1 dB/Hz above, capped
// at +1 dB, with a +2.5 dB spike at 900 Hz and a deep −40 dB notch at 200 Hz (outside the window).
// Edges and means of a piecewise-linear curve, interpolated and integrated exactly, against
// numbers of order 100–1000 Hz: round-off of a few operations on them, with room.
constexpr double kEdgeRoundOffHz = 1e-9;
constexpr double kMeanRoundOffDb = 1e-9;
// The relative width, a quotient of two such numbers.
constexpr double kWidthRoundOff = testing::kRoundOff;
// A grid point "at" the spike or notch frequency; far below the 2.5 Hz grid step.
constexpr double kOnGridPointHz = 1e-9;

double Curve(double f) {
  if (std::abs(f - 900.0) < kOnGridPointHz) return 2.5;
  if (std::abs(f - 200.0) < kOnGridPointHz) return -40.0;
  const double v = f < 500.0 ? -20.0 + 0.2 * (500.0 - f) : -20.0 + 0.1 * (f - 500.0);
  return std::min(v, 1.0);
}

struct Sampled {
  Eigen::VectorXd f, a;
};

Sampled Sample(double start, double step, double stop) {
  std::vector<double> f;
  for (double x = start; x <= stop + kOnGridPointHz; x += step) f.push_back(x);
  Sampled s{Eigen::Map<Eigen::VectorXd>(f.data(), static_cast<Eigen::Index>(f.size())),
            Eigen::VectorXd(static_cast<Eigen::Index>(f.size()))};
  for (Eigen::Index k = 0; k < s.f.size(); ++k) s.a[k] = Curve(s.f[k]);
  return s;
}

TEST(BandgapTest, EdgesDepthMeanWidthAndSpilloverOfAKnownCurve) {
  // Grid 100, 102.5, … hits the kink at 500 Hz, so the trapezoidal mean is exact too.
  const Sampled s = Sample(100.0, 2.5, 1000.0);
  BandgapOptions o;
  o.fc_hz = 500.0;
  const BandgapMetrics m = ComputeBandgapMetrics(s.f, s.a, o);
  EXPECT_DOUBLE_EQ(m.depth_db, -20.0);
  EXPECT_DOUBLE_EQ(m.f_depth_hz, 500.0);
  ASSERT_EQ(m.bands.size(), 3u);
  // X = 6: A = −6 at 500 − 14/0.2 = 430 Hz and 500 + 14/0.1 = 640 Hz.
  const Band& b6 = m.bands[1];
  EXPECT_EQ(b6.threshold_db, 6.0);
  ASSERT_TRUE(b6.found);
  EXPECT_NEAR(b6.f_lo_hz, 430.0, kEdgeRoundOffHz);
  EXPECT_NEAR(b6.f_hi_hz, 640.0, kEdgeRoundOffHz);
  // Mean: (∫ over the left leg + ∫ over the right leg)/210 = (−910 − 1820)/210 = −13 dB.
  EXPECT_NEAR(b6.mean_db, -13.0, kMeanRoundOffDb);
  EXPECT_NEAR(b6.rel_width, 210.0 / 500.0, kWidthRoundOff);
  EXPECT_DOUBLE_EQ(b6.spillover_db, 2.5);
  EXPECT_DOUBLE_EQ(b6.f_spillover_hz, 900.0);
  EXPECT_TRUE(b6.valid());
  // X = 3 and 10: edges at 500 − 17/0.2, 500 + 17/0.1 and 500 − 10/0.2, 500 + 10/0.1.
  EXPECT_NEAR(m.bands[0].f_lo_hz, 415.0, kEdgeRoundOffHz);
  EXPECT_NEAR(m.bands[0].f_hi_hz, 670.0, kEdgeRoundOffHz);
  EXPECT_NEAR(m.bands[2].f_lo_hz, 450.0, kEdgeRoundOffHz);
  EXPECT_NEAR(m.bands[2].f_hi_hz, 600.0, kEdgeRoundOffHz);
}

TEST(BandgapTest, EdgesAreInterpolatedBetweenGridPoints) {
  // A grid that misses the edges and the kink: the edges are still exact (A is linear between
  // the bracketing points), the depth is the deepest grid point.
  constexpr double kStepHz = 3.3;  // the deepest grid point lies within one step of the kink
  const Sampled s = Sample(301.0, kStepHz, 999.0);
  BandgapOptions o;
  const BandgapMetrics m = ComputeBandgapMetrics(s.f, s.a, o);
  EXPECT_NEAR(m.bands[1].f_lo_hz, 430.0, kEdgeRoundOffHz);
  EXPECT_NEAR(m.bands[1].f_hi_hz, 640.0, kEdgeRoundOffHz);
  EXPECT_GT(m.depth_db, -20.0);
  EXPECT_LT(std::abs(m.f_depth_hz - 500.0), kStepHz);
}

TEST(BandgapTest, AThresholdDeeperThanTheDepthHasNoBand) {
  const Sampled s = Sample(100.0, 2.5, 1000.0);
  BandgapOptions o;
  o.thresholds_db = {25.0};
  const BandgapMetrics m = ComputeBandgapMetrics(s.f, s.a, o);
  ASSERT_EQ(m.bands.size(), 1u);
  EXPECT_FALSE(m.bands[0].found);
  EXPECT_FALSE(m.bands[0].valid());
}

TEST(BandgapTest, ABandReachingTheGridEndStopsThere) {
  const Sampled s = Sample(450.0, 2.5, 1000.0);
  BandgapOptions o;
  o.window_lo = 0.9;  // 450 Hz: the first grid point
  const BandgapMetrics m = ComputeBandgapMetrics(s.f, s.a, o);
  const Band& b = m.bands[0];  // X = 3: would start at 415 Hz
  EXPECT_TRUE(b.open_lo);
  EXPECT_FALSE(b.open_hi);
  EXPECT_EQ(b.f_lo_hz, 450.0);
}

TEST(BandgapTest, LightlyDampedClosedLoopPolesInsideTheBandInvalidateIt) {
  const Sampled s = Sample(100.0, 2.5, 1000.0);
  auto pole = [](double hz, double zeta) {
    const double wn = 2 * std::numbers::pi * hz;
    return std::complex<double>(-zeta * wn, wn * std::sqrt(1 - zeta * zeta));
  };
  Eigen::VectorXcd poles(3);
  poles << pole(520.0, 0.05), pole(2000.0, 0.001), pole(300.0, 0.001);
  BandgapOptions o;
  EXPECT_TRUE(ComputeBandgapMetrics(s.f, s.a, o, poles).bands[1].valid());
  poles(0) = pole(520.0, 0.001);
  const BandgapMetrics m = ComputeBandgapMetrics(s.f, s.a, o, poles);
  ASSERT_EQ(m.bands[1].light_poles.size(), 1u);
  EXPECT_FALSE(m.bands[1].valid());
}

TEST(BandgapTest, RejectsBadInput) {
  const Sampled s = Sample(100.0, 2.5, 1000.0);
  BandgapOptions o;
  o.fc_hz = 5000.0;  // window 4250–6500 Hz: no grid point
  EXPECT_THROW(ComputeBandgapMetrics(s.f, s.a, o), std::invalid_argument);
  o = BandgapOptions{};
  o.thresholds_db = {-3.0};
  EXPECT_THROW(ComputeBandgapMetrics(s.f, s.a, o), std::invalid_argument);
  EXPECT_THROW(ComputeBandgapMetrics(s.f, s.a.head(3), BandgapOptions{}), std::invalid_argument);
  Eigen::VectorXd backwards = s.f.reverse();
  EXPECT_THROW(ComputeBandgapMetrics(backwards, s.a, BandgapOptions{}), std::invalid_argument);
}

TEST(BandWindowTest, DefaultsAreTheOnesEveryOptionsStructStartsFrom) {
  const BandWindow w;
  EXPECT_NO_THROW(w.Validate());
  EXPECT_EQ(BandgapOptions{}.window_lo, w.window_lo);
  EXPECT_EQ(BandgapOptions{}.window_hi, w.window_hi);
  EXPECT_LT(w.window_lo, w.band_lo);  // the depth window holds the band
  EXPECT_GT(w.window_hi, w.band_hi);
  EXPECT_THROW((BandWindow{0.0, 1.3, 0.9, 1.25}.Validate()), std::invalid_argument);
  EXPECT_THROW((BandWindow{0.85, 1.3, 1.25, 0.9}.Validate()), std::invalid_argument);
  EXPECT_THROW((BandWindow{0.85, std::nan(""), 0.9, 1.25}.Validate()), std::invalid_argument);
}

TEST(BandWindowTest, ThePreferredBandIsSixDecibelsWhenListedElseTheFirst) {
  EXPECT_EQ(PreferredBandIndex({3.0, 6.0, 10.0}), 1);
  EXPECT_EQ(PreferredBandIndex({6.0}), 0);
  EXPECT_EQ(PreferredBandIndex({3.0, 10.0}), 0);
  EXPECT_THROW(PreferredBandIndex({}), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::analysis
