#include "metabeam/study/run.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <stdexcept>
#include <string>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/control/controller_bank.h"
#include "metabeam/io/project.h"
#include "study/quick_study.h"

namespace metabeam::study {
namespace {

// The closed loop by (I + G C)⁻¹ G and the closed-loop transmissibility by the analysis
// module's full solve are two routes to one number: they agree to round-off.
constexpr double kRoutesAgree = 1e-9;
// The design helper puts the gains at the margin by a bisection of the gain limit to
// 1e-6 relative (control::FindGainLimit); the margin it reports is 1/that limit.
constexpr double kMarginResolution = 1e-3;
// The sweep's gains are fractions of its limit: one product each, far below this.
constexpr double kSweepGainTol = 1e-9;

using testing::NoExperiment;
using testing::QuickProject;
using testing::QuickStudy;

TEST(StudyTest, ClosedLoopMatchesTheTransmissibilityOfTheFullSolve) {
  const Study& s = QuickStudy();
  ASSERT_TRUE(s.baseline.stability.stable);
  ASSERT_EQ(s.loop_closed.num_frequencies(), s.grid.size());
  // d at actuator e: y = G_cl(:, e) d, so x_n/x_e = G_cl(n, e)/G_cl(e, e).
  const int n = s.plant.num_cells(), e = s.project.analysis.excitation - 1;
  const Eigen::VectorXcd reference = s.baseline.closed_loop.EndToEnd();
  for (int k = 0; k < s.grid.size(); ++k) {
    const std::complex<double> ratio = s.loop_closed(k, n - 1, e) / s.loop_closed(k, e, e);
    EXPECT_LT(std::abs(ratio - reference(k)), kRoutesAgree * std::abs(reference(k))) << k;
  }
}

TEST(StudyTest, ClosedLoopResponseSolvesTheLoopEquationInEveryColumnWithDistinctGains) {
  // Distinct gains per cell tell (I + G C)⁻¹ G from (I + C G)⁻¹ G and the columns apart:
  // y = G (d − C y) for every injected d, i.e. G_cl + G C G_cl = G.
  const Study& s = QuickStudy();
  std::vector<control::ResonantLowPass> laws = s.bank.laws();
  for (size_t i = 0; i < laws.size(); ++i) laws[i].gain *= 0.3 + 0.1 * static_cast<double>(i);
  const control::ControllerBank bank = control::ControllerBank::PerCell(laws);
  const lti::FrequencyResponse closed = analysis::ClosedLoopResponse(s.loop_open, bank);
  const Eigen::MatrixXcd C = bank.Evaluate(s.grid);
  for (int k = 0; k < s.grid.size(); k += 7) {
    const Eigen::MatrixXcd G = s.loop_open.Matrix(k), T = closed.Matrix(k);
    const Eigen::MatrixXcd residual = T + G * C.row(k).transpose().asDiagonal() * T - G;
    EXPECT_LT(residual.norm(), kRoutesAgree * G.norm()) << k;
  }
}

TEST(StudyTest, DesignsEveryTargetAndTimesEveryStage) {
  const Study& s = QuickStudy();
  ASSERT_EQ(s.targets.size(), 2u);
  EXPECT_EQ(s.targets[0].fc_hz, 500.0);
  EXPECT_EQ(s.targets[1].fc_hz, 120.0);
  for (const TargetStudy& t : s.targets) {
    ASSERT_TRUE(t.stable) << t.message;
    // At the margin, or below it where the spillover limit lowered the gains.
    if (t.design.spillover_limited)
      EXPECT_LT(t.design.margin, analysis::DesignGoal{}.margin);
    else
      EXPECT_NEAR(t.design.margin, analysis::DesignGoal{}.margin, kMarginResolution);
    // The design's gains are at half the limit: the loop is stable, with poles left of 0.
    EXPECT_TRUE(t.stability.stable);
    EXPECT_LT(t.design.result.strain.depth_db, -3.0) << t.fc_hz;
    EXPECT_EQ(t.cells.cells.size(), 7u);
    EXPECT_TRUE(t.modes_near.empty());  // a plant file has no mode shapes
  }
  EXPECT_FALSE(s.experiment.has_value());
  EXPECT_EQ(s.experiment_message, "not run");
  std::vector<std::string> stages;
  for (const StageTime& t : s.timings) stages.push_back(t.stage);
  EXPECT_EQ(stages,
            (std::vector<std::string>{"plant", "stability and the project's controller",
                                      "designs at f_c = 500, 120 Hz", "gain and damping sweeps",
                                      "graded and uniform designs for 350–700 Hz",
                                      "the paper's mechanism, gain study and trends"}));
  // Every stage RunStudy announced is counted (no experiment asked for here).
  EXPECT_EQ(static_cast<int>(stages.size()), StudyStageCount(QuickProject(), NoExperiment()));
}

TEST(StudyTest, DesignsKeepThePerCellSignsOfTheProject) {
  // controller.sign as a list: cell 7 against the sign rule. The designs keep it.
  io::Project p = QuickProject();
  p.analysis.targets_hz = {500.0};
  p.controller.bank.signs = {-1.0, -1.0, -1.0, -1.0, -1.0, -1.0, 1.0};
  const Study s = RunStudy(p, NoExperiment());
  ASSERT_EQ(s.targets.size(), 1u);
  ASSERT_TRUE(s.targets[0].stable) << s.targets[0].message;
  ASSERT_EQ(s.targets[0].design.laws.size(), 7u);
  for (size_t i = 0; i < 7; ++i)
    EXPECT_EQ(s.targets[0].design.laws[i].sign, p.controller.bank.signs[i]) << i;
}

TEST(StudyTest, GainSweepDeepensTheGapBelowTheLimit) {
  const Study& s = QuickStudy();
  ASSERT_EQ(s.gain_sweep.size(), 5u);
  for (const SweepCurve& c : s.gain_sweep) EXPECT_TRUE(c.stable) << c.value;  // all below 1
  // More gain, deeper gap (the paper's gain figure), up to near the limit.
  EXPECT_LT(s.gain_sweep[3].metrics.depth_db, s.gain_sweep[0].metrics.depth_db);
  EXPECT_NEAR(s.gain_sweep[0].gain, 0.1 * s.sweep_gain_limit, kSweepGainTol * s.sweep_gain_limit);
  ASSERT_EQ(s.damping_sweep.size(), 5u);
}

TEST(StudyTest, ATargetOutsideTheGridIsRefusedWithTheField) {
  io::Project p = QuickProject();
  p.analysis.targets_hz = {500.0, 5000.0};
  try {
    RunStudy(p, NoExperiment());
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("analysis.targets_hz[1] = 5000 Hz"), std::string::npos)
        << e.what();
  }
}

TEST(StudyTest, ExcitingTheLastCellIsRefusedWithTheField) {
  io::Project p = QuickProject();
  p.analysis.excitation = 7;
  try {
    RunStudy(p, NoExperiment());
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("analysis.excitation"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace metabeam::study
