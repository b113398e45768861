#include "metabeam/analysis/design.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "metabeam/analysis/attenuation.h"
#include "metabeam/beam/twin.h"
#include "metabeam/control/stability.h"
#include "testing/test_plants.h"
#include "testing/tolerances.h"

namespace metabeam::analysis {
namespace {

// Two attenuation curves computed from the same ratios by the same formula.
constexpr double kSameCurveDb = 1e-12;
// The objective of two designs that may be the same design reached by two routes: equal up to
// the round-off of a mean over ~200 grid points of values of ~10 dB.
constexpr double kObjectiveRoundOffDb = 1e-12;
// Gains this far (relative) on either side of a limit found to 1e-10 are decisively stable or
// unstable, while a limit off by more would fail.
constexpr double kAroundTheLimit = 1e-6;
// The sweep brackets its limits to 1e-5 relative (its own bisection), FindGainLimit to 1e-10:
// they agree to the sweep's bracket, twice for safety, and margins g/limit to one bracket.
constexpr double kSweepLimitTol = 2e-5;
constexpr double kSweepMarginTol = 1e-5;
// A sensor high-pass within a decade of a target takes at least half of the band's mean
// attenuation (the fraction kept is below this).
constexpr double kHalfTheAttenuation = 0.5;
// Going from half to 0.9 of the gain limit deepens the seed's bands by more than a decibel.
constexpr double kDeeperNearTheLimitDb = 1.0;
// Switching off the cell that matters most (at 500 Hz, the last one) loses more than this.
constexpr double kMostImportantCellDb = 0.3;

const beam::Twin& Seed() {
  static const beam::Twin twin = beam::BuildTwin(beam::BeamSpec::Seed());
  return twin;
}

// The seed grid (docs/theory.md §10), thinned to 2000 points to keep the debug build quick.
const DesignEvaluator& Evaluator() {
  static const DesignEvaluator evaluator(Seed().plant,
                                         lti::FrequencyGrid::LogarithmicHz(1.0, 2000.0, 2000));
  return evaluator;
}

control::ControllerBank Identical(double sign, double gain, double zeta, double fc_hz) {
  return control::ControllerBank::Identical(7, {sign, gain, zeta, 2 * M_PI * fc_hz});
}

double TrueLimit(double zeta, double fc_hz) {
  const control::GainLimit limit =
      control::FindGainLimit(Seed().plant, Identical(-1, 1, zeta, fc_hz));
  EXPECT_EQ(limit.status, control::GainLimitStatus::kFound);
  return limit.scale_limit;
}

std::string fmt_width(double lo, double hi) {
  char text[64];
  std::snprintf(text, sizeof text, "%.1f–%.1f Hz", lo, hi);
  return text;
}

double Mean(const DesignEvaluator::Result& r, double fc_hz) {
  return MeanAttenuationDb(Evaluator().grid(), r.attenuation_db, 0.9 * fc_hz, 1.25 * fc_hz);
}

TEST(DesignTest, SeedTargetsFromHighToLowOpenBandgapsAtTheDefaultMargin) {
  for (double fc : {500.0, 250.0, 120.0, 40.0}) {
    const double limit = TrueLimit(0.1, fc);
    BandgapOptions o;
    o.fc_hz = fc;
    const auto half = Evaluator().Evaluate(Identical(-1, 0.5 * limit, 0.1, fc), o);
    ASSERT_TRUE(half.stable) << fc;
    EXPECT_LE(Mean(half, fc), -3.0) << "f_c = " << fc;
    // Toward the limit the band deepens; past it the loop is unstable, never a bandgap.
    const auto near = Evaluator().Evaluate(Identical(-1, 0.9 * limit, 0.1, fc), o);
    ASSERT_TRUE(near.stable) << fc;
    EXPECT_LT(Mean(near, fc), Mean(half, fc) - kDeeperNearTheLimitDb) << fc;
    const auto over = Evaluator().Evaluate(Identical(-1, 1.05 * limit, 0.1, fc), o);
    EXPECT_FALSE(over.stable) << fc;
    EXPECT_GT(over.unstable_poles.size(), 0) << fc;
    EXPECT_EQ(over.attenuation_db.size(), 0) << fc;
    // The true limit lies below the quasi-static one (charge-amplifier high-pass, feedthrough).
    EXPECT_LT(limit, 1.0 / Seed().quasi_static_gain(0, 0)) << fc;
  }
}

TEST(DesignTest, FlippingTheSignMakesTheSeedLoopUnstableAtTheDefaultGain) {
  const double g = 0.5 / Seed().quasi_static_gain(0, 0);
  EXPECT_TRUE(control::AnalyzeStability(Seed().plant, Identical(-1, g, 0.1, 500)).stable);
  EXPECT_FALSE(control::AnalyzeStability(Seed().plant, Identical(+1, g, 0.1, 500)).stable);
}

TEST(DesignTest, SwitchingOffEveryCellRecoversTheOpenLoopExactly) {
  std::vector<control::ResonantLowPass> off(7, {-1, 0.0, 0.1, 2 * M_PI * 500});
  const auto r =
      Evaluator().Evaluate(control::ControllerBank::PerCell(off), BandgapOptions{}, true);
  ASSERT_TRUE(r.stable);
  EXPECT_EQ(r.closed_loop_ratio, Evaluator().open_loop_ratio());
  EXPECT_EQ(r.attenuation_db.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(r.rms_attenuation_db.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(r.ratio_attenuation_db.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(r.tip_attenuation_db.cwiseAbs().maxCoeff(), 0.0);
}

TEST(DesignTest, EveryRatioTheRmsAndTheTipAreReported) {
  const double fc = 500.0, g = 0.5 * TrueLimit(0.1, fc);
  BandgapOptions o;
  o.fc_hz = fc;
  const auto r = Evaluator().Evaluate(Identical(-1, g, 0.1, fc), o, true);
  ASSERT_TRUE(r.stable);
  ASSERT_EQ(r.ratio_attenuation_db.cols(), 7);
  // The last column is the end-to-end ratio; the excited cell's own ratio is 1 in both loops.
  EXPECT_LT((r.ratio_attenuation_db.col(6) - r.attenuation_db).cwiseAbs().maxCoeff(), kSameCurveDb);
  EXPECT_EQ(r.ratio_attenuation_db.col(0).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(r.rms_attenuation_db.size(), Evaluator().grid().size());
  EXPECT_LT(r.rms.depth_db, -3.0);
  ASSERT_TRUE(r.tip.has_value());
  EXPECT_LT(r.tip->depth_db, -3.0);
}

TEST(DesignTest, CellImportanceAndTheModesNearTheTarget) {
  const double fc = 500.0, g = 0.5 * TrueLimit(0.1, fc);
  const std::vector<control::ResonantLowPass> laws(7, {-1, g, 0.1, 2 * M_PI * fc});
  const CellImportance imp = AnalyzeCellImportance(Evaluator(), laws, 0.9 * fc, 1.25 * fc);
  ASSERT_EQ(imp.cells.size(), 7u);
  EXPECT_LT(imp.mean_db, -3.0);
  double most = 0.0;
  for (const CellContribution& c : imp.cells) {
    EXPECT_TRUE(c.stable);
    most = std::max(most, c.lost_db);
  }
  EXPECT_GT(most, kMostImportantCellDb);
  std::printf("cell importance at %g Hz (mean %.2f dB):", fc, imp.mean_db);
  for (const CellContribution& c : imp.cells) std::printf(" %d:%+.2f", c.cell, c.lost_db);
  std::printf(" dB lost\n");
  const std::vector<int> near = ModesNear(Seed().frequencies_hz, fc);
  ASSERT_EQ(near.size(), 2u);
  EXPECT_LT(Seed().frequencies_hz(near[0]), fc);
  EXPECT_GE(Seed().frequencies_hz(near[1]), fc);
  EXPECT_EQ(ModesNear(Seed().frequencies_hz, 1.0), std::vector<int>{0});
  EXPECT_EQ(ModesNear(Seed().frequencies_hz, 1e6), std::vector<int>{20});
}

TEST(DesignTest, DesignHelperMeetsTheMarginAndBeatsTheDefaultDesign) {
  DesignGoal goal;
  goal.fc_hz = 500.0;
  goal.max_spillover_db = std::numeric_limits<double>::infinity();  // the margin alone
  goal.signs = -Eigen::VectorXd::Ones(7);
  const DesignChoice d = DesignController(Evaluator(), goal);
  ASSERT_TRUE(d.result.stable);
  EXPECT_GE(d.zeta, goal.zeta_min);
  EXPECT_LE(d.zeta, goal.zeta_max);
  // The gains sit at the margin: twice them is the true limit.
  auto scaled = [&](double k) {
    std::vector<control::ResonantLowPass> laws = d.laws;
    for (auto& l : laws) l.gain *= k;
    return control::AnalyzeStability(Seed().plant, control::ControllerBank::PerCell(laws)).stable;
  };
  EXPECT_TRUE(scaled(2.0 * (1 - kAroundTheLimit)));
  EXPECT_FALSE(scaled(2.0 * (1 + kAroundTheLimit)));
  // ζ = 0.1 is on the search grid, so the result is at least as good as the default design.
  const double g = 0.5 * TrueLimit(0.1, 500.0);
  const auto def = Evaluator().Evaluate(Identical(-1, g, 0.1, 500.0), BandgapOptions{});
  EXPECT_LE(d.mean_db, Mean(def, 500.0) + kObjectiveRoundOffDb);
  // Per-cell gains start from the identical design and only accept improvements.
  goal.per_cell = true;
  const DesignChoice p = DesignController(Evaluator(), goal);
  EXPECT_LE(p.mean_db, d.mean_db + kObjectiveRoundOffDb);
  EXPECT_TRUE(p.result.stable);
  std::printf(
      "design at 500 Hz: identical ζ = %.3f, g = %.3f, mean %.2f dB; per cell mean %.2f dB\n",
      d.zeta, d.gains[0], d.mean_db, p.mean_db);
  goal.margin = 1.5;
  EXPECT_THROW(DesignController(Evaluator(), goal), std::invalid_argument);
}

TEST(DesignTest, SweepPointsMatchSingleEvaluationsAndTheirLimits) {
  SweepSpec spec;
  const double limit = TrueLimit(0.1, 250.0);
  spec.gains = {0.0, 0.5 * limit, 1.1 * limit};
  spec.zetas = {0.1, 0.2};
  spec.fcs_hz = {250.0};
  spec.signs = -Eigen::VectorXd::Ones(7);
  int calls = 0;
  const std::vector<SweepPoint> pts = RunSweep(Evaluator(), spec, 2, [&](int done, int total) {
    ++calls;
    EXPECT_LE(done, total);
  });
  ASSERT_EQ(pts.size(), 6u);
  EXPECT_EQ(calls, 6);
  EXPECT_EQ(pts[1].gain, 0.5 * limit);
  EXPECT_EQ(pts[3].zeta, 0.2);
  EXPECT_NEAR(pts[1].gain_limit / limit, 1.0, kSweepLimitTol);
  EXPECT_NEAR(pts[1].margin, 0.5, kSweepMarginTol);
  EXPECT_TRUE(pts[0].result.stable);
  EXPECT_EQ(pts[0].result.attenuation_db.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_FALSE(pts[2].result.stable);
  BandgapOptions o;
  o.fc_hz = 250.0;
  const auto single = Evaluator().Evaluate(Identical(-1, 0.5 * limit, 0.1, 250.0), o);
  EXPECT_EQ(pts[1].result.strain.depth_db, single.strain.depth_db);
  ASSERT_TRUE(pts[1].result.tip.has_value());
  EXPECT_EQ(pts[1].result.tip->depth_db, single.tip->depth_db);
}

TEST(DesignTest, ADenseSweepBracketsTheLimitWithItsOwnVerdicts) {
  // 20 gains, 17 of them stable: the limit comes from bisecting the sweep's own bracket.
  const double limit = TrueLimit(0.15, 120.0);
  SweepSpec spec;
  for (int k = 1; k <= 20; ++k) spec.gains.push_back(limit * 1.2 * k / 20.0);
  spec.zetas = {0.15};
  spec.fcs_hz = {120.0};
  spec.signs = -Eigen::VectorXd::Ones(7);
  const std::vector<SweepPoint> pts = RunSweep(Evaluator(), spec);
  ASSERT_EQ(pts.size(), 20u);
  int stable = 0;
  for (const SweepPoint& p : pts) {
    stable += p.result.stable ? 1 : 0;
    EXPECT_EQ(p.result.stable, p.gain < limit) << p.gain;
    EXPECT_NEAR(p.gain_limit / limit, 1.0, kSweepLimitTol);
  }
  EXPECT_EQ(stable, 16);
}

TEST(DesignTest, ASweepStartingAboveAnUnstableRangeDoesNotTrustItsOwnBracket) {
  // σ = +1 at f_c = 10 Hz: stable at small gains, unstable in a middle range, stable again
  // above it. Sweep gains that start inside the upper window must not be called below the limit.
  SweepSpec spec;
  for (int k = 0; k < 18; ++k) spec.gains.push_back(40.0 + 260.0 * k / 17.0);
  spec.zetas = {0.1};
  spec.fcs_hz = {10.0};
  spec.signs = Eigen::VectorXd::Ones(7);
  const control::GainLimit limit =
      control::FindGainLimit(Seed().plant, Identical(+1, 1.0, 0.1, 10.0));
  ASSERT_EQ(limit.status, control::GainLimitStatus::kFound);
  const std::vector<SweepPoint> pts = RunSweep(Evaluator(), spec);
  for (const SweepPoint& p : pts) {
    EXPECT_NEAR(p.gain_limit / limit.scale_limit, 1.0, kSweepLimitTol);
    EXPECT_GT(p.margin, 1.0);
  }
}

TEST(DesignTest, SweepErrorsAreExceptionsNotAborts) {
  SweepSpec spec;
  spec.gains = {1.0};
  spec.zetas = {0.1};
  spec.fcs_hz = {1e6};  // the window lies beyond the grid
  spec.signs = -Eigen::VectorXd::Ones(7);
  EXPECT_THROW(RunSweep(Evaluator(), spec), std::invalid_argument);
  spec.fcs_hz = {500.0};
  spec.gains = {1e300};  // a non-finite closed loop, thrown inside the parallel loop
  EXPECT_THROW(RunSweep(Evaluator(), spec, 2), std::invalid_argument);
}

TEST(DesignTest, ARaisedSensorHighPassWeakensTheLowFrequencyBands) {
  // The paper blames the electrical high-pass for weaker bands at low frequency. The charge
  // amplifier's corner is raised by lowering R_f; each design sits at half its own gain limit.
  // A corner f_hp adds the phase lead atan(f_hp/f_c) at the target and lowers the gain limit,
  // so targets near the corner lose their band while a target far above it keeps one.
  const std::vector<double> corners_hz = {0.4, 4.0, 20.0};
  const std::vector<double> targets_hz = {500.0, 120.0, 40.0};
  // mean[c][t]: mean A over [0.9, 1.25] f_c; band6[c][t]: whether the 6 dB band exists.
  std::vector<std::vector<double>> mean(corners_hz.size());
  std::vector<std::vector<bool>> band6(corners_hz.size());
  for (size_t c = 0; c < corners_hz.size(); ++c) {
    beam::BeamSpec spec = beam::BeamSpec::Seed();
    spec.electrical.charge_amplifier.feedback_resistance =
        1 / (2 * M_PI * corners_hz[c] * spec.electrical.charge_amplifier.feedback_capacitance);
    const beam::Twin twin = beam::BuildTwin(spec);
    const DesignEvaluator ev(twin.plant, lti::FrequencyGrid::LogarithmicHz(1.0, 2000.0, 2000));
    std::printf("sensor high-pass %5.1f Hz:", corners_hz[c]);
    for (double fc : targets_hz) {
      const control::GainLimit lim = control::FindGainLimit(twin.plant, Identical(-1, 1, 0.1, fc));
      ASSERT_EQ(lim.status, control::GainLimitStatus::kFound) << corners_hz[c] << " Hz, " << fc;
      BandgapOptions o;
      o.fc_hz = fc;
      const auto r = ev.Evaluate(Identical(-1, 0.5 * lim.scale_limit, 0.1, fc), o);
      ASSERT_TRUE(r.stable) << "half the limit is stable; corner " << corners_hz[c] << ", " << fc;
      const Band& b = r.strain.bands[1];
      mean[c].push_back(MeanAttenuationDb(ev.grid(), r.attenuation_db, 0.9 * fc, 1.25 * fc));
      band6[c].push_back(b.found);
      std::printf("  f_c %g: mean %.2f dB, 6 dB band %s", fc, mean[c].back(),
                  b.found ? fmt_width(b.f_lo_hz, b.f_hi_hz).c_str() : "none");
    }
    std::printf("\n");
  }
  const size_t seed = 0, raised = corners_hz.size() - 1;  // 0.4 Hz and 20 Hz
  // With the seed's 0.4 Hz corner every target has a 6 dB band.
  for (size_t t = 0; t < targets_hz.size(); ++t) EXPECT_TRUE(band6[seed][t]) << targets_hz[t];
  for (size_t t = 1; t < targets_hz.size(); ++t) {  // the low targets, 120 and 40 Hz
    // Each raise of the corner weakens the band ...
    for (size_t c = 1; c < corners_hz.size(); ++c)
      EXPECT_GT(mean[c][t], mean[c - 1][t]) << targets_hz[t] << " Hz, corner " << corners_hz[c];
    // ... and a corner within a decade of the target (20 Hz against 40 and 120 Hz: a lead of
    // 27° and 9.5° at f_c, with the lower limit) takes at least half of its mean attenuation
    // and the whole 6 dB band.
    EXPECT_GT(mean[raised][t], kHalfTheAttenuation * mean[seed][t]) << targets_hz[t];
    EXPECT_FALSE(band6[raised][t]) << targets_hz[t];
  }
  // 500 Hz lies 25 corners above 20 Hz (a lead of 2.3°): it keeps its 6 dB band, and the lowest
  // target loses more of its attenuation than the highest.
  EXPECT_TRUE(band6[raised][0]);
  EXPECT_GT(mean[raised][2] - mean[seed][2], mean[raised][0] - mean[seed][0]);
}

TEST(DesignTest, AnUnstableOpenLoopIsAnOutcomeNotAnError) {
  // Two cells, one with a pole at +1 rad/s: no gain makes the loop stable.
  Eigen::MatrixXd A(2, 2);
  A << 1.0, 0.0, 0.0, -1.0;
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(2, 2);
  const lti::Plant plant(lti::StateSpace(A, I, I, 0.1 * I), testing::SquareRoles(2));
  const DesignEvaluator evaluator(plant, lti::FrequencyGrid::LogarithmicHz(1.0, 100.0, 200));
  DesignGoal goal;
  goal.fc_hz = 20.0;
  goal.signs = Eigen::VectorXd::Constant(2, -1.0);
  const DesignChoice d = DesignController(evaluator, goal);
  EXPECT_EQ(d.status, DesignStatus::kUnstableAtZero);
  EXPECT_FALSE(d.designed());
  EXPECT_FALSE(d.message.empty());
  EXPECT_TRUE(d.laws.empty());
  EXPECT_STREQ(ToString(d.status), "unstable_at_zero");
  const CellImportance c = AnalyzeCellImportance(
      evaluator, {{-1.0, 1.0, 0.1, 2 * M_PI * 20.0}, {-1.0, 1.0, 0.1, 2 * M_PI * 20.0}}, 18.0,
      25.0);
  EXPECT_EQ(c.status, CellImportanceStatus::kUnstableDesign);
  EXPECT_TRUE(c.cells.empty());
}

}  // namespace
}  // namespace metabeam::analysis

namespace metabeam::analysis {
namespace {

TEST(SpilloverTest, IsTheLargestValueInTheRangeOutsideTheBand) {
  const lti::FrequencyGrid grid = lti::FrequencyGrid::LinearHz(0.0, 100.0, 101);  // 1 Hz steps
  Eigen::VectorXd a(101);
  for (int k = 0; k <= 100; ++k) a(k) = -std::abs(k - 50.0) * 0.1;  // peak 0 dB at 50 Hz
  a(30) = 4.0;   // inside the range, outside the band
  a(55) = 9.0;   // inside the band: ignored
  a(90) = 12.0;  // outside the range: ignored
  const auto [db, hz] = SpilloverDb(grid, a, 45.0, 60.0, 20.0, 80.0);
  EXPECT_EQ(db, 4.0);
  EXPECT_NEAR(hz, 30.0, 1e-12);
  const auto [none_db, none_hz] = SpilloverDb(grid, a, 10.0, 90.0, 20.0, 80.0);
  EXPECT_EQ(none_db, 0.0);  // no point outside the band inside the range
  EXPECT_EQ(none_hz, 0.0);
}

}  // namespace
}  // namespace metabeam::analysis
