#include "metabeam/control/stability.h"

#include <gtest/gtest.h>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/lti/frequency_evaluation.h"
#include "testing/test_plants.h"
#include "testing/tolerances.h"

namespace metabeam::control {
namespace {

// The bisection stops at a 1e-10 relative bracket; eigenvalues near the origin are accurate to
// ~ε‖A‖, which moves the crossing by far less than this.
constexpr double kLimitTol = 1e-6;

// The closed-loop model's Hessenberg evaluation against an n×n LU of the cube.
constexpr double kInterconnectionTol = 1e-10;

TEST(StabilityTest, ClosedLoopStateSpaceHasTheFrequencyDomainClosedLoop) {
  // Invariant: the closed-loop model evaluated at jω equals (I + G C)⁻¹ G from the cube.
  const lti::Plant plant = testing::IdealCollocatedPlant(3, 6, 0.01, 0.2);
  const ControllerBank bank = ControllerBank::PerCell(
      {{-1.0, 1.0, 0.1, 900.0}, {-1.0, 2.0, 0.2, 800.0}, {-1.0, 0.5, 0.1, 1e3}});
  const lti::FrequencyGrid grid = lti::FrequencyGrid::Logarithmic(10.0, 1e5, 120);
  const lti::FrequencyResponse cl = lti::EvaluateFrequencyResponse(CloseLoop(plant, bank), grid);
  const lti::FrequencyResponse G = plant.LoopResponse(grid);
  const Eigen::MatrixXcd c = bank.Evaluate(grid);
  for (int k = 0; k < grid.size(); ++k) {
    Eigen::MatrixXcd M = G.Matrix(k) * c.row(k).transpose().asDiagonal();
    M.diagonal().array() += 1.0;
    const Eigen::MatrixXcd expected = M.partialPivLu().solve(Eigen::MatrixXcd(G.Matrix(k)));
    EXPECT_LT(testing::RelativeToLargest(cl.Matrix(k), expected), kInterconnectionTol)
        << "at ω = " << grid[k];
  }
}

// Cells 2 and 4 of an ideal plant with their sensors wired the other way round: G_ii^qs < 0.
lti::Plant MixedSignPlant(int n, double g0) {
  const lti::ModalStateSpace m = testing::IdealCollocatedModal(n, 12, 0.01, g0);
  Eigen::VectorXd flip = Eigen::VectorXd::Ones(n);
  flip[1] = flip[3] = -1.0;
  return lti::Plant(lti::ModalStateSpace(m.omega(), m.zeta(), m.b(), flip.asDiagonal() * m.c(),
                                         flip.asDiagonal() * m.D()),
                    testing::SquareRoles(n));
}

TEST(StabilityTest, SignRuleIsMinusTheSignOfTheQuasiStaticGain) {
  const lti::Plant plant = MixedSignPlant(5, 0.2);
  const Eigen::VectorXd qs = plant.QuasiStaticGains();
  const Eigen::VectorXd s = DefaultSigns(plant);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(s[i], qs[i] > 0.0 ? -1.0 : 1.0) << "cell " << i + 1;
  }
  EXPECT_EQ(s[1], 1.0);
  EXPECT_EQ(s[0], -1.0);
}

TEST(StabilityTest, SignRuleGivesTheQuasiStaticLimitOnMixedWiring) {
  // Flipping a sensor and its controller's sign leaves the loop unchanged, so the limit of the
  // rule's signs is still 1/g0; a single cell with the wrong sign makes the loop unstable.
  const double g0 = 0.2;
  const lti::Plant plant = MixedSignPlant(5, g0);
  const Eigen::VectorXd s = DefaultSigns(plant);
  std::vector<ResonantLowPass> laws;
  for (int i = 0; i < 5; ++i) laws.push_back({s[i], 1.0, 0.1, 2000.0});
  const GainLimit limit = FindGainLimit(plant, ControllerBank::PerCell(laws));
  ASSERT_EQ(limit.status, GainLimitStatus::kFound);
  EXPECT_NEAR(limit.scale_limit, 1.0 / g0, kLimitTol / g0);
  laws[3].sign = -laws[3].sign;
  EXPECT_FALSE(
      AnalyzeStability(plant, ControllerBank::PerCell(laws).WithGainScaled(0.5 / g0)).stable);
}

// One mode at 10 rad/s with no damping: its poles lie exactly on the imaginary axis.
lti::Plant UndampedPlant() {
  Eigen::VectorXd w(1), z(1);
  w << 10.0;
  z << 0.0;
  return lti::Plant(lti::ModalStateSpace(w, z, Eigen::MatrixXd::Ones(1, 1),
                                         Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Zero(1, 1)),
                    testing::SquareRoles(1));
}

TEST(StabilityTest, AnUndampedPlantIsNotCalledStable) {
  // Poles exactly on the imaginary axis: round-off must not decide the verdict.
  const lti::Plant plant = UndampedPlant();
  const ControllerBank bank = ControllerBank::Identical(1, {-1.0, 0.001, 0.1, 100.0});
  EXPECT_FALSE(AnalyzeStability(plant, bank.WithGainScaled(0.0)).stable);
  EXPECT_EQ(FindGainLimit(plant, bank).status, GainLimitStatus::kUnstableAtZero);
}

TEST(StabilityTest, TheInstabilityIsNegativeExactlyWhenTheVerdictIsStable) {
  const double g0 = 0.107;
  const lti::Plant plant = testing::IdealCollocatedPlant(7, 20, 0.01, g0);
  const ControllerBank bank = ControllerBank::Identical(7, {-1.0, 1.0, 0.1, 2.0 * M_PI * 500.0});
  for (double scale : {0.0, 1.0, 5.0, 0.999 / g0, 1.001 / g0, 2.0 / g0}) {
    const StabilityReport r = AnalyzeStability(plant, bank.WithGainScaled(scale));
    EXPECT_EQ(r.Instability() < 0.0, r.stable) << "scale " << scale;
    EXPECT_DOUBLE_EQ(r.Instability(), r.poles[0].real() + r.margin);
  }
  // An undamped pole sits on the axis: not stable, so the measure is not negative.
  const lti::Plant undamped = UndampedPlant();
  const ControllerBank one = ControllerBank::Identical(1, {-1.0, 0.0, 0.1, 100.0});
  EXPECT_GE(AnalyzeStability(undamped, one).Instability(), 0.0);
}

TEST(StabilityTest, TheLimitOfAnIdealCollocatedPlantIsTheQuasiStaticLimit) {
  // Negative-imaginary theory: with G(0) = g0 I and C(0) = −g I, the positive-feedback loop is
  // stable exactly for g < 1/g0 (Lanzon & Petersen 2008, DC-gain condition).
  const double g0 = 0.107;
  const lti::Plant plant = testing::IdealCollocatedPlant(7, 20, 0.01, g0);
  const Eigen::VectorXd sign = DefaultSigns(plant);
  EXPECT_TRUE((sign.array() == -1.0).all());
  const ControllerBank bank = ControllerBank::Identical(7, {sign[0], 1.0, 0.1, 2.0 * M_PI * 500.0});
  const GainLimit limit = FindGainLimit(plant, bank);
  ASSERT_EQ(limit.status, GainLimitStatus::kFound) << limit.message;
  EXPECT_TRUE(limit.identical_gains);
  EXPECT_NEAR(limit.gain_limit, 1.0 / g0, kLimitTol / g0);
  EXPECT_NEAR(limit.qs_limit[3], 1.0 / g0, testing::kRoundOff / g0);
  EXPECT_TRUE(AnalyzeStability(plant, bank.WithGainScaled(0.99 / g0)).stable);
  EXPECT_FALSE(AnalyzeStability(plant, bank.WithGainScaled(1.01 / g0)).stable);
}

TEST(StabilityTest, LimitWithStaticCouplingIsSetByTheLargestEigenvalueOfGAtZero) {
  // Same theory with coupled statics: stable iff g λ_max(G(0)) < 1.
  lti::ModalStateSpace m = testing::IdealCollocatedModal(4, 12, 0.01, 0.1);
  Eigen::MatrixXd D = m.D();
  D(0, 1) += 0.02;
  D(1, 0) += 0.02;
  D(2, 3) -= 0.03;
  D(3, 2) -= 0.03;
  const lti::Plant plant(lti::ModalStateSpace(m.omega(), m.zeta(), m.b(), m.c(), D),
                         testing::SquareRoles(4));
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(plant.StaticLoopGain());
  const double lambda_max = es.eigenvalues().maxCoeff();
  const GainLimit limit =
      FindGainLimit(plant, ControllerBank::Identical(4, {-1.0, 1.0, 0.1, 3000.0}));
  ASSERT_EQ(limit.status, GainLimitStatus::kFound);
  EXPECT_NEAR(limit.gain_limit, 1.0 / lambda_max, kLimitTol / lambda_max);
  EXPECT_GT(limit.gain_limit, 0.0);
  EXPECT_LT(limit.gain_limit, limit.qs_limit.minCoeff());  // coupling lowers the limit
}

TEST(StabilityTest, TheOppositeSignIsUnstable) {
  const lti::Plant plant = testing::IdealCollocatedPlant(7, 20, 0.01, 0.107);
  const double g = 0.5 / 0.107;
  const StabilityReport right =
      AnalyzeStability(plant, ControllerBank::Identical(7, {-1.0, g, 0.1, 2.0 * M_PI * 500.0}));
  const StabilityReport wrong =
      AnalyzeStability(plant, ControllerBank::Identical(7, {+1.0, g, 0.1, 2.0 * M_PI * 500.0}));
  EXPECT_TRUE(right.stable) << right.message;
  EXPECT_FALSE(wrong.stable) << wrong.message;
  EXPECT_FALSE(wrong.unstable_poles.empty());
  EXPECT_GE(wrong.poles[0].real(), 0.0);
  // Poles are sorted by real part, largest first.
  for (Eigen::Index i = 1; i < right.poles.size(); ++i)
    EXPECT_GE(right.poles[i - 1].real(), right.poles[i].real());
}

TEST(StabilityTest, UnstableOpenLoopIsReportedNotSearched) {
  Eigen::MatrixXd A(2, 2), B(2, 1), C(1, 2), D = Eigen::MatrixXd::Zero(1, 1);
  A << 0, 1, -100, 0.5;  // negative damping
  B << 0, 1;
  C << 1, 0;
  const lti::Plant plant(lti::StateSpace(A, B, C, D), testing::SquareRoles(1));
  const GainLimit limit =
      FindGainLimit(plant, ControllerBank::Identical(1, {-1.0, 1.0, 0.1, 10.0}));
  EXPECT_EQ(limit.status, GainLimitStatus::kUnstableAtZero);
  EXPECT_EQ(std::string(ToString(limit.status)), "unstable_at_zero");
}

TEST(StabilityTest, APoleAtZeroLeavesNoQuasiStaticGainButStillAVerdict) {
  const lti::Plant plant(lti::StateSpace(Eigen::MatrixXd::Zero(1, 1), Eigen::MatrixXd::Ones(1, 1),
                                         Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Zero(1, 1)),
                         testing::SquareRoles(1));
  EXPECT_THROW(DefaultSigns(plant), std::invalid_argument);
  const GainLimit limit = FindGainLimit(plant, ControllerBank::Identical(1, {1.0, 1.0, 0.1, 10.0}));
  EXPECT_EQ(limit.qs_gain.size(), 0);
  EXPECT_EQ(limit.status, GainLimitStatus::kUnstableAtZero);  // an integrator is not stable
}

TEST(StabilityTest, ZeroGainsAreReportedAndAWrongBankSizeRejected) {
  const lti::Plant plant = testing::IdealCollocatedPlant(2, 4, 0.01, 0.2);
  const GainLimit zero = FindGainLimit(plant, ControllerBank::Identical(2, {-1.0, 0.0, 0.1, 10.0}));
  EXPECT_EQ(zero.status, GainLimitStatus::kZeroGains);
  EXPECT_EQ(zero.qs_gain.size(), 2);
  EXPECT_THROW(CloseLoop(plant, ControllerBank::Identical(3, {-1.0, 1.0, 0.1, 10.0})),
               std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::control
