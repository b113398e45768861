#include "metabeam/analysis/sweep.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "metabeam/analysis/attenuation.h"
#include "metabeam/analysis/closed_loop.h"
#include "metabeam/control/loop_plant.h"
#include "metabeam/control/stability.h"
#include "metabeam/lti/frequency_evaluation.h"
#include "testing/test_plants.h"
#include "testing/tolerances.h"

namespace metabeam::analysis {
namespace {

// The evaluator's engine against the full LU solve of ClosedLoopTransmissibility, entry by
// entry: the engine's documented agreement (closed_loop_engine.h).
constexpr double kEngineTol = 1e-10;
// Attenuations of ratios that agree to kEngineTol: 20/ln 10 · kEngineTol dB, with room.
constexpr double kAttenuationTolDb = 1e-8;
// The tip's closed loop by the evaluator's eigen sum or LU against the closed-loop state-space
// model evaluated by a Hessenberg solve: both backward stable near the 1 % modes.
constexpr double kTipTol = testing::kResonantSolve;
// In dB: 20/ln 10 ≈ 8.7 times that.
constexpr double kTipTolDb = 10.0 * kTipTol;
// A controller at half the limit attenuates x_n/x_1 near its target by more than the 3 dB of
// the smallest reported band (the bandgap thresholds are 3, 6 and 10 dB).
constexpr double kHalfLimitDepthDb = -3.0;
// The sweep brackets its limits to 1e-5 relative (its own bisection), FindGainLimit to 1e-10:
// they agree to the sweep's bracket, twice for safety.
constexpr double kSweepBracketTol = 2e-5;

constexpr int kCells = 4;
constexpr double kG0 = 0.2;  // G(0) = g0 I, so the quasi-static gain limit is 1/g0

// An ideal collocated plant with a base-acceleration input and a tip output: input kCells is
// a_base, output kCells is w_tip, each with seeded residues of the size of the loop's.
lti::Plant PlantWithTip() {
  const lti::ModalStateSpace loop = testing::IdealCollocatedModal(kCells, 8, 0.01, kG0, 3);
  const int N = loop.num_modes();
  Eigen::MatrixXd b(kCells + 1, N), c(kCells + 1, N),
      D = Eigen::MatrixXd::Zero(kCells + 1, kCells + 1);
  b.topRows(kCells) = loop.b();
  c.topRows(kCells) = loop.c();
  for (int r = 0; r < N; ++r) {
    b(kCells, r) = 0.3 * loop.b()(r % kCells, r) * (r % 2 ? -1.0 : 1.0);
    c(kCells, r) = 0.5 * loop.c()((r + 1) % kCells, r);
  }
  D.topLeftCorner(kCells, kCells) = loop.D();
  lti::ChannelRoles roles = testing::SquareRoles(kCells);
  roles.disturbances = {kCells};
  roles.performance = {kCells};
  return lti::Plant(lti::ModalStateSpace(loop.omega(), loop.zeta(), b, c, D), roles);
}

const lti::Plant& TipPlant() {
  static const lti::Plant plant = PlantWithTip();
  return plant;
}

lti::FrequencyGrid Grid() { return lti::FrequencyGrid::LogarithmicHz(5.0, 5000.0, 600); }

const DesignEvaluator& SweepEvaluator() {
  static const DesignEvaluator evaluator(TipPlant(), Grid());
  return evaluator;
}

control::ControllerBank Identical(double gain, double zeta, double fc_hz) {
  return control::ControllerBank::Identical(kCells, {-1.0, gain, zeta, lti::kTwoPi * fc_hz});
}

BandgapOptions At(double fc_hz) {
  BandgapOptions o;
  o.fc_hz = fc_hz;
  return o;
}

// Every metric of two results, exactly.
void ExpectSameResult(const DesignEvaluator::Result& a, const DesignEvaluator::Result& b) {
  ASSERT_EQ(a.stable, b.stable);
  EXPECT_EQ(a.unstable_poles, b.unstable_poles);
  EXPECT_EQ(a.attenuation_db, b.attenuation_db);
  EXPECT_EQ(a.rms_attenuation_db, b.rms_attenuation_db);
  EXPECT_EQ(a.tip_attenuation_db, b.tip_attenuation_db);
  EXPECT_EQ(a.strain.depth_db, b.strain.depth_db);
  EXPECT_EQ(a.strain.f_depth_hz, b.strain.f_depth_hz);
  ASSERT_EQ(a.strain.bands.size(), b.strain.bands.size());
  for (size_t k = 0; k < a.strain.bands.size(); ++k) {
    EXPECT_EQ(a.strain.bands[k].f_lo_hz, b.strain.bands[k].f_lo_hz);
    EXPECT_EQ(a.strain.bands[k].f_hi_hz, b.strain.bands[k].f_hi_hz);
    EXPECT_EQ(a.strain.bands[k].mean_db, b.strain.bands[k].mean_db);
  }
  EXPECT_EQ(a.rms.depth_db, b.rms.depth_db);
  ASSERT_EQ(a.tip.has_value(), b.tip.has_value());
  if (a.tip) {
    EXPECT_EQ(a.tip->depth_db, b.tip->depth_db);
  }
}

TEST(SweepTest, EvaluatorMatchesTheDirectClosedLoopComputation) {
  const double fc = 300.0;
  const control::ControllerBank bank = Identical(0.5 / kG0, 0.1, fc);
  const DesignEvaluator::Result r = SweepEvaluator().Evaluate(bank, At(fc), true);
  ASSERT_TRUE(r.stable);
  EXPECT_EQ(r.unstable_poles.size(), 0);
  // Open and closed loop by the full solve of closed_loop.h.
  const lti::FrequencyResponse G = TipPlant().LoopResponse(Grid());
  const Transmissibility ol = OpenLoopTransmissibility(G);
  const Transmissibility cl = ClosedLoopTransmissibility(G, bank);
  EXPECT_EQ(SweepEvaluator().open_loop_ratio(), ol.EndToEnd());
  EXPECT_LT(testing::EntrywiseRelative(r.closed_loop_ratio, cl.EndToEnd()), kEngineTol);
  const Eigen::VectorXd a = AttenuationDb(ol.EndToEnd(), cl.EndToEnd());
  EXPECT_LT((r.attenuation_db - a).cwiseAbs().maxCoeff(), kAttenuationTolDb);
  for (int k = 1; k < kCells; ++k) {
    const Eigen::VectorXd ak = AttenuationDb(ol.ratio.col(k), cl.ratio.col(k));
    EXPECT_LT((r.ratio_attenuation_db.col(k) - ak).cwiseAbs().maxCoeff(), kAttenuationTolDb) << k;
  }
  // The RMS metric: sqrt(Σ_k |x_k|²/n) closed over open.
  const Eigen::VectorXd rms = 20.0 * (cl.response.cwiseAbs2().rowwise().mean().cwiseSqrt().array() /
                                      ol.response.cwiseAbs2().rowwise().mean().cwiseSqrt().array())
                                         .log10();
  EXPECT_LT((r.rms_attenuation_db - rms).cwiseAbs().maxCoeff(), kAttenuationTolDb);
  // The metrics are those of the bandgap module on these curves, with the closed-loop poles.
  const control::StabilityReport stability = control::AnalyzeStability(TipPlant(), bank);
  const BandgapMetrics m =
      ComputeBandgapMetrics(Grid().hz(), r.attenuation_db, At(fc), stability.poles);
  EXPECT_EQ(r.strain.depth_db, m.depth_db);
  EXPECT_EQ(r.strain.f_depth_hz, m.f_depth_hz);
  EXPECT_LT(r.strain.depth_db, kHalfLimitDepthDb);
}

TEST(SweepTest, AMeasuredLoopGivesTheStateSpaceRoutesCurvesOnTheSameGrid) {
  // The loop known only by its response on a grid fine and wide enough for the Nyquist route:
  // the same G, so the same curves to round-off, and the same verdict.
  const lti::FrequencyGrid grid = lti::FrequencyGrid::LogarithmicHz(0.01, 2e5, 4000);
  const control::LoopPlant measured = control::LoopPlant::Measured(
      TipPlant().LoopResponse(grid), TipPlant().QuasiStaticLoopGain(), {}, "tip.uff");
  const DesignEvaluator data(measured, grid), model(TipPlant(), grid);
  EXPECT_FALSE(data.has_tip());  // a measured loop has no disturbance or performance channel
  for (double fraction : {0.3, 0.8}) {
    const double fc = 300.0;
    const control::ControllerBank bank = Identical(fraction / kG0, 0.1, fc);
    const DesignEvaluator::Result a = data.Evaluate(bank, At(fc), true);
    const DesignEvaluator::Result b = model.Evaluate(bank, At(fc), true);
    ASSERT_TRUE(b.stable);
    ASSERT_TRUE(a.stable) << fraction;
    EXPECT_LT(testing::EntrywiseRelative(a.closed_loop_ratio, b.closed_loop_ratio), 1e-12);
    EXPECT_LT((a.attenuation_db - b.attenuation_db).cwiseAbs().maxCoeff(), 1e-10);
    EXPECT_LT((a.rms_attenuation_db - b.rms_attenuation_db).cwiseAbs().maxCoeff(), 1e-10);
  }
  // Beyond the limit (1/g0 here: the ideal collocated loop goes unstable through s = 0).
  EXPECT_FALSE(data.Evaluate(Identical(1.1 / kG0, 0.1, 300.0), At(300.0)).stable);
}

TEST(SweepTest, TipMetricIsTheClosedLoopStateSpaceModelsTipChannel) {
  const double fc = 300.0;
  const control::ControllerBank bank = Identical(0.5 / kG0, 0.1, fc);
  const DesignEvaluator::Result r = SweepEvaluator().Evaluate(bank, At(fc));
  ASSERT_TRUE(SweepEvaluator().has_tip());
  ASSERT_TRUE(r.tip.has_value());
  // The closed-loop model's a_base → w_tip entry, against the open-loop plant's.
  const lti::FrequencyResponse closed =
      lti::EvaluateFrequencyResponse(control::CloseLoop(TipPlant(), bank), Grid());
  const lti::FrequencyResponse open = TipPlant().FullResponse(Grid());
  const Eigen::VectorXd expected =
      AttenuationDb(open.Channel(kCells, kCells), closed.Channel(kCells, kCells));
  EXPECT_LT((r.tip_attenuation_db - expected).cwiseAbs().maxCoeff(), kTipTolDb);
  // Per-cell controllers take the LU route for the tip; the same comparison holds.
  const control::ControllerBank per_cell =
      control::ControllerBank::PerCell({{-1.0, 1.0, 0.1, lti::kTwoPi * fc},
                                        {-1.0, 2.0, 0.15, lti::kTwoPi * fc},
                                        {-1.0, 1.5, 0.1, lti::kTwoPi * 1.1 * fc},
                                        {-1.0, 2.5, 0.12, lti::kTwoPi * fc}});
  const DesignEvaluator::Result p = SweepEvaluator().Evaluate(per_cell, At(fc));
  ASSERT_TRUE(p.stable);
  const lti::FrequencyResponse closed_p =
      lti::EvaluateFrequencyResponse(control::CloseLoop(TipPlant(), per_cell), Grid());
  const Eigen::VectorXd expected_p =
      AttenuationDb(open.Channel(kCells, kCells), closed_p.Channel(kCells, kCells));
  EXPECT_LT((p.tip_attenuation_db - expected_p).cwiseAbs().maxCoeff(), kTipTolDb);
}

TEST(SweepTest, AnUnstableDesignHasItsPolesAndNoMetrics) {
  // σ = −1 on G(0) = g0 I: the quasi-static limit is g < 1/g0, exactly the true one for this
  // ideal plant, so twice it is unstable.
  const control::ControllerBank bank = Identical(2.0 / kG0, 0.1, 300.0);
  const DesignEvaluator::Result r = SweepEvaluator().Evaluate(bank, At(300.0), true);
  EXPECT_FALSE(r.stable);
  EXPECT_GT(r.unstable_poles.size(), 0);
  for (Eigen::Index k = 0; k < r.unstable_poles.size(); ++k)
    EXPECT_GE(r.unstable_poles[k].real(), -control::AnalyzeStability(TipPlant(), bank).margin);
  EXPECT_EQ(r.attenuation_db.size(), 0);
  EXPECT_EQ(r.closed_loop_ratio.size(), 0);
  EXPECT_FALSE(r.tip.has_value());
}

TEST(SweepTest, AnotherExcitedCellUsesItsOwnRatios) {
  const DesignEvaluator second(TipPlant(), Grid(), 1);
  EXPECT_EQ(second.excitation(), 1);
  const lti::FrequencyResponse G = TipPlant().LoopResponse(Grid());
  EXPECT_EQ(second.open_loop_ratio(), OpenLoopTransmissibility(G, 1).EndToEnd());
  const control::ControllerBank bank = Identical(0.5 / kG0, 0.1, 300.0);
  const DesignEvaluator::Result r = second.Evaluate(bank, At(300.0), true);
  ASSERT_TRUE(r.stable);
  EXPECT_LT(testing::EntrywiseRelative(r.closed_loop_ratio,
                                       ClosedLoopTransmissibility(G, bank, 1).EndToEnd()),
            kEngineTol);
  // x_2/x_2 = 1 in both loops.
  EXPECT_EQ(r.ratio_attenuation_db.col(1).cwiseAbs().maxCoeff(), 0.0);
}

SweepSpec ThreeByTwoByTwo() {
  SweepSpec spec;
  spec.gains = {0.0, 0.5 / kG0, 0.9 / kG0, 1.5 / kG0};
  spec.zetas = {0.1, 0.3};
  spec.fcs_hz = {200.0, 600.0};
  spec.signs = -Eigen::VectorXd::Ones(kCells);
  return spec;
}

TEST(SweepTest, RunSweepPointsAreThePerPointEvaluationsInGainZetaTargetOrder) {
  const SweepSpec spec = ThreeByTwoByTwo();
  const std::vector<SweepPoint> pts = RunSweep(SweepEvaluator(), spec, 2);
  ASSERT_EQ(pts.size(), 16u);
  for (size_t k = 0; k < pts.size(); ++k) {
    // Gain fastest, then ζ, then f_c.
    EXPECT_EQ(pts[k].gain, spec.gains[k % 4]) << k;
    EXPECT_EQ(pts[k].zeta, spec.zetas[(k / 4) % 2]) << k;
    EXPECT_EQ(pts[k].fc_hz, spec.fcs_hz[k / 8]) << k;
    const DesignEvaluator::Result single = SweepEvaluator().Evaluate(
        Identical(pts[k].gain, pts[k].zeta, pts[k].fc_hz), At(pts[k].fc_hz));
    ExpectSameResult(pts[k].result, single);
  }
}

TEST(SweepTest, SweepLimitsAndVerdictsAgreeWithFindGainLimit) {
  const SweepSpec spec = ThreeByTwoByTwo();
  const std::vector<SweepPoint> pts = RunSweep(SweepEvaluator(), spec);
  for (const SweepPoint& p : pts) {
    const control::GainLimit limit =
        control::FindGainLimit(TipPlant(), Identical(1.0, p.zeta, p.fc_hz));
    ASSERT_EQ(limit.status, control::GainLimitStatus::kFound);
    EXPECT_NEAR(p.gain_limit / limit.scale_limit, 1.0, kSweepBracketTol)
        << p.zeta << " " << p.fc_hz;
    EXPECT_EQ(p.result.stable, p.gain < limit.scale_limit) << p.gain;
    EXPECT_EQ(p.margin, p.gain / p.gain_limit);
    // The stability verdict is the eigenvalue verdict of the closed loop.
    EXPECT_EQ(p.result.stable,
              control::AnalyzeStability(TipPlant(), Identical(p.gain, p.zeta, p.fc_hz)).stable);
  }
}

TEST(SweepTest, TheThreadCountDoesNotChangeTheResults) {
  SweepSpec spec = ThreeByTwoByTwo();
  spec.keep_curves = true;
  const std::vector<SweepPoint> one = RunSweep(SweepEvaluator(), spec, 1);
  const std::vector<SweepPoint> two = RunSweep(SweepEvaluator(), spec, 2);
  ASSERT_EQ(one.size(), two.size());
  for (size_t k = 0; k < one.size(); ++k) {
    EXPECT_EQ(one[k].gain_limit, two[k].gain_limit) << k;
    EXPECT_EQ(one[k].margin, two[k].margin) << k;
    EXPECT_EQ(one[k].result.closed_loop_ratio, two[k].result.closed_loop_ratio) << k;
    ExpectSameResult(one[k].result, two[k].result);
  }
}

TEST(SweepTest, ProgressCountsEveryPointOnce) {
  const SweepSpec spec = ThreeByTwoByTwo();
  std::vector<int> seen;
  RunSweep(SweepEvaluator(), spec, 2, [&](int done, int total) {
    EXPECT_EQ(total, 16);
    seen.push_back(done);
  });
  ASSERT_EQ(seen.size(), 16u);
  for (size_t k = 0; k < seen.size(); ++k) EXPECT_EQ(seen[k], static_cast<int>(k) + 1);
}

TEST(SweepTest, BadSpecsAndExcitationsThrowInvalidArgument) {
  auto with = [](auto change) {
    SweepSpec spec = ThreeByTwoByTwo();
    change(spec);
    return spec;
  };
  const std::vector<SweepSpec> bad = {
      with([](SweepSpec& s) { s.gains.clear(); }),
      with([](SweepSpec& s) { s.gains[1] = -1.0; }),
      with([](SweepSpec& s) { s.gains[1] = std::numeric_limits<double>::infinity(); }),
      with([](SweepSpec& s) { s.zetas[0] = 0.0; }),
      with([](SweepSpec& s) { s.fcs_hz[0] = -100.0; }),
      with([](SweepSpec& s) { s.signs = -Eigen::VectorXd::Ones(kCells - 1); }),
      with([](SweepSpec& s) { s.signs[2] = 0.5; }),
      with([](SweepSpec& s) { s.bandgap.window_lo = 2.0; }),
      with([](SweepSpec& s) { s.fcs_hz[1] = 1e5; }),  // the window lies beyond the grid
  };
  for (size_t k = 0; k < bad.size(); ++k)
    EXPECT_THROW(RunSweep(SweepEvaluator(), bad[k]), std::invalid_argument) << "case " << k;
  EXPECT_THROW(DesignEvaluator(TipPlant(), Grid(), kCells - 1), std::invalid_argument);
  EXPECT_THROW(DesignEvaluator(TipPlant(), Grid(), -1), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::analysis
