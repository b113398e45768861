#include "metabeam/analysis/closed_loop_engine.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>

#include "testing/test_plants.h"

namespace metabeam::analysis {
namespace {

// Relative to the largest entry of each frequency's row, the fast routes agree with the LU
// reference as tightly as the two reference methods do with each other.
constexpr double kAgree = 1e-11;
// Entry by entry the eigen route is looser: it sums n terms of the size of the largest entry, so
// an entry 1e3 times smaller (a cross-coupled sensor at low frequency) keeps ~n·cond(V)·ε of
// that larger size (cond(V) ≤ 1e3 by the engine's option; measured up to 5.5e-11).
constexpr double kAgreeEntrywise = 1e-10;

double WorstRowRelative(const Eigen::MatrixXcd& a, const Eigen::MatrixXcd& b) {
  double worst = 0.0;
  for (Eigen::Index k = 0; k < a.rows(); ++k)
    worst = std::max(worst, testing::RelativeToLargest(a.row(k), b.row(k)));
  return worst;
}

lti::FrequencyResponse Plant7() {
  return testing::IdealCollocatedPlant(7, 20, 0.01, 0.107)
      .LoopResponse(lti::FrequencyGrid::LogarithmicHz(1.0, 2000.0, 2000));
}

std::vector<control::ControllerBank> Banks() {
  std::vector<control::ControllerBank> banks;
  for (double fc : {40.0, 120.0, 250.0, 500.0})
    for (double g : {0.5, 2.0, 4.67, 9.0})
      banks.push_back(control::ControllerBank::Identical(7, {-1.0, g, 0.1, 2.0 * M_PI * fc}));
  std::vector<control::ResonantLowPass> laws;
  for (int i = 0; i < 7; ++i)
    laws.push_back({-1.0, 1.0 + i, 0.05 + 0.03 * i, 2.0 * M_PI * (300.0 + 40.0 * i)});
  banks.push_back(control::ControllerBank::PerCell(laws));
  return banks;
}

TEST(ClosedLoopEngineTest, BothRoutesAgreeWithTheFullSolve) {
  const lti::FrequencyResponse G = Plant7();
  for (int j : {0, 4}) {
    const ClosedLoopEngine engine(G, j);
    Transmissibility out;
    for (const auto& bank : Banks()) {
      engine.Evaluate(bank, &out);
      const Transmissibility ref = ClosedLoopTransmissibility(G, bank, j);
      EXPECT_LT(WorstRowRelative(out.response, ref.response), kAgree) << bank.IsIdentical();
      EXPECT_LT(testing::EntrywiseRelative(out.response, ref.response), kAgreeEntrywise);
      EXPECT_LT(testing::EntrywiseRelative(out.ratio, ref.ratio), kAgreeEntrywise);
      EXPECT_EQ(out.excitation, j);
    }
  }
}

TEST(ClosedLoopEngineTest, PerCellRouteOnIdenticalControllersAgreesToo) {
  const lti::FrequencyResponse G = Plant7();
  const ClosedLoopEngine engine(G);
  const control::ControllerBank bank =
      control::ControllerBank::Identical(7, {-1.0, 4.67, 0.1, 2.0 * M_PI * 500.0});
  Transmissibility out;
  engine.EvaluatePerCell(bank.Evaluate(G.grid()), &out);
  EXPECT_LT(testing::EntrywiseRelative(out.ratio, ClosedLoopTransmissibility(G, bank).ratio),
            kAgree);
}

TEST(ClosedLoopEngineTest, FallbacksGiveTheSameAnswer) {
  // Every frequency of the eigen route, and every one the per-cell routes would pivot, goes to
  // the LU fallback: the result must not change.
  const lti::FrequencyResponse G = Plant7();
  ClosedLoopEngineOptions strict;
  strict.max_eigenvector_condition = 1.0;  // no eigenvector matrix is that well conditioned
  strict.min_pivot_ratio = 1.0;            // pivoting whenever a row below is larger
  const ClosedLoopEngine engine(G, 0, strict);
  EXPECT_EQ(engine.num_eigen_fallbacks(), G.num_frequencies());
  Transmissibility out;
  for (const auto& bank : Banks()) {
    engine.Evaluate(bank, &out);
    EXPECT_LT(testing::EntrywiseRelative(out.ratio, ClosedLoopTransmissibility(G, bank).ratio),
              kAgree);
  }
  EXPECT_LT(ClosedLoopEngine(G).num_eigen_fallbacks(), G.num_frequencies() / 10);
}

TEST(ClosedLoopEngineTest, OneRatioIsEvaluatesColumn) {
  // The one-ratio route reads two rows of the eigen-structure; it must give Evaluate's column
  // to round-off for every sensor, excitation and bank, and through the LU fallback too.
  const lti::FrequencyResponse G = Plant7();
  ClosedLoopEngineOptions strict;
  strict.max_eigenvector_condition = 1.0;
  for (const ClosedLoopEngineOptions& options : {ClosedLoopEngineOptions{}, strict}) {
    for (int j : {0, 4}) {
      const ClosedLoopEngine engine(G, j, options);
      Transmissibility all;
      Eigen::VectorXcd one;
      for (const auto& bank : Banks()) {
        engine.Evaluate(bank, &all);
        for (int k = 0; k < 7; ++k) {
          engine.EvaluateRatio(bank, k, &one);
          ASSERT_EQ(one.size(), G.num_frequencies());
          EXPECT_LT(testing::EntrywiseRelative(one, all.ratio.col(k)), 1e-13)
              << "j " << j << " k " << k << " identical " << bank.IsIdentical();
          const Transmissibility ref = ClosedLoopTransmissibility(G, bank, j);
          EXPECT_LT(testing::EntrywiseRelative(one, ref.ratio.col(k)), kAgreeEntrywise);
        }
      }
    }
  }
  const ClosedLoopEngine engine(G);
  Eigen::VectorXcd one;
  EXPECT_THROW(engine.EvaluateRatio(Banks()[0], 7, &one), std::invalid_argument);
  EXPECT_THROW(engine.EvaluateRatio(Banks()[0], -1, &one), std::invalid_argument);
  EXPECT_THROW(engine.EvaluateRatio(control::ControllerBank::Identical(3, {-1.0, 1.0, 0.1, 3000.0}),
                                    1, &one),
               std::invalid_argument);
}

TEST(ClosedLoopEngineTest, KernelsAloneGiveTheAnswer) {
  // With the fallbacks switched off (no condition or pivot limit), the answer must come from the
  // vectorized kernels themselves: a kernel that only flagged frequencies would fail here.
  const lti::FrequencyResponse G = Plant7();
  for (bool symmetric : {true, false}) {
    ClosedLoopEngineOptions lax;
    lax.max_eigenvector_condition = 1e300;
    lax.min_pivot_ratio = 1e-300;
    lax.use_symmetric_route = symmetric;
    const ClosedLoopEngine engine(G, 0, lax);
    EXPECT_EQ(engine.num_eigen_fallbacks(), 0);
    Transmissibility out;
    for (const auto& bank : Banks()) {
      engine.Evaluate(bank, &out);
      const Transmissibility ref = ClosedLoopTransmissibility(G, bank);
      EXPECT_LT(WorstRowRelative(out.response, ref.response), kAgree) << symmetric;
      EXPECT_LT(testing::EntrywiseRelative(out.ratio, ref.ratio), kAgreeEntrywise) << symmetric;
    }
  }
}

TEST(ClosedLoopEngineTest, SymmetricAndGeneralPerCellRoutesAgree) {
  const lti::FrequencyResponse G = Plant7();
  const ClosedLoopEngine symmetric(G);
  ClosedLoopEngineOptions general_only;
  general_only.use_symmetric_route = false;
  const ClosedLoopEngine general(G, 0, general_only);
  EXPECT_TRUE(symmetric.symmetric());
  EXPECT_FALSE(general.symmetric());
  const control::ControllerBank bank = Banks().back();  // per-cell
  ASSERT_FALSE(bank.IsIdentical());
  Transmissibility a, b;
  symmetric.Evaluate(bank, &a);
  general.Evaluate(bank, &b);
  const Transmissibility ref = ClosedLoopTransmissibility(G, bank);
  EXPECT_LT(testing::EntrywiseRelative(a.ratio, ref.ratio), kAgree);
  EXPECT_LT(testing::EntrywiseRelative(b.ratio, ref.ratio), kAgree);
}

TEST(ClosedLoopEngineTest, AsymmetricPlantTakesTheGeneralRoute) {
  // Different sensor amplifier gains break the symmetry of G.
  lti::ModalStateSpace m = testing::IdealCollocatedModal(5, 12, 0.01, 0.2);
  Eigen::VectorXd gain(5);
  gain << 1.0, 2.0, 0.5, 1.5, 3.0;
  const lti::Plant plant(lti::ModalStateSpace(m.omega(), m.zeta(), m.b(), gain.asDiagonal() * m.c(),
                                              gain.asDiagonal() * m.D()),
                         testing::SquareRoles(5));
  const lti::FrequencyResponse G =
      plant.LoopResponse(lti::FrequencyGrid::LogarithmicHz(1.0, 2000.0, 500));
  const ClosedLoopEngine engine(G);
  EXPECT_FALSE(engine.symmetric());
  std::vector<control::ResonantLowPass> laws;
  for (int i = 0; i < 5; ++i)
    laws.push_back({-1.0, 0.5 + 0.2 * i, 0.1, 2.0 * M_PI * (200.0 + 30.0 * i)});
  const control::ControllerBank bank = control::ControllerBank::PerCell(laws);
  Transmissibility out;
  engine.Evaluate(bank, &out);
  EXPECT_LT(testing::EntrywiseRelative(out.ratio, ClosedLoopTransmissibility(G, bank).ratio),
            kAgree);
}

TEST(ClosedLoopEngineTest, ACellSwitchedOffIsSolvedByTheFallback) {
  // C_3 = 0 everywhere: the symmetric route's C⁻¹ does not exist, the LU fallback takes over.
  const lti::FrequencyResponse G = Plant7();
  const ClosedLoopEngine engine(G);
  std::vector<control::ResonantLowPass> laws = Banks().back().laws();
  laws[2].gain = 0.0;
  const control::ControllerBank bank = control::ControllerBank::PerCell(laws);
  Transmissibility out;
  engine.Evaluate(bank, &out);
  EXPECT_TRUE(out.ratio.allFinite());
  EXPECT_LT(testing::EntrywiseRelative(out.ratio, ClosedLoopTransmissibility(G, bank).ratio),
            kAgree);
}

TEST(ClosedLoopEngineTest, ParallelEvaluationEqualsSequential) {
  const lti::FrequencyResponse G = Plant7();
  const ClosedLoopEngine engine(G);
  const auto banks = Banks();
  const std::vector<Transmissibility> many = engine.EvaluateMany(banks, 2);
  ASSERT_EQ(many.size(), banks.size());
  for (size_t s = 0; s < banks.size(); ++s) {
    Transmissibility one;
    engine.Evaluate(banks[s], &one);
    EXPECT_EQ((many[s].ratio - one.ratio).cwiseAbs().maxCoeff(), 0.0);
  }
}

TEST(ClosedLoopEngineTest, RejectsMismatchedInput) {
  const lti::FrequencyResponse G = Plant7();
  const ClosedLoopEngine engine(G);
  Transmissibility out;
  EXPECT_THROW(engine.Evaluate(control::ControllerBank::Identical(2, {}), &out),
               std::invalid_argument);
  EXPECT_THROW(engine.EvaluateIdentical(Eigen::VectorXcd::Zero(3), &out), std::invalid_argument);
  EXPECT_THROW(ClosedLoopEngine(G, 9), std::invalid_argument);
}

TEST(EigenvectorConditionTest, IsTheProductOfTheOneNormsOfVAndItsInverse) {
  // A diagonal V: ‖V‖₁‖V⁻¹‖₁ = max|d| / min|d|.
  const Eigen::Vector3cd d(2.0, std::complex<double>(0.0, -8.0), 0.5);
  const Eigen::MatrixXcd V = d.asDiagonal();
  const Eigen::MatrixXcd Vinv = d.cwiseInverse().asDiagonal();
  EXPECT_DOUBLE_EQ(EigenvectorCondition(V, Vinv), 8.0 / 0.5);
  // A unipotent upper triangle: ‖V‖₁ = 1 + |a|, V⁻¹ has −a in the corner.
  Eigen::MatrixXcd U = Eigen::MatrixXcd::Identity(2, 2), Uinv = U;
  U(0, 1) = 3.0;
  Uinv(0, 1) = -3.0;
  EXPECT_DOUBLE_EQ(EigenvectorCondition(U, Uinv), 16.0);
  Uinv(1, 1) = std::nan("");
  EXPECT_TRUE(std::isinf(EigenvectorCondition(U, Uinv)));
}

}  // namespace
}  // namespace metabeam::analysis
