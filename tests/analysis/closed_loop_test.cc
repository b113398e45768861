#include "metabeam/analysis/closed_loop.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <complex>

#include "testing/test_plants.h"

namespace metabeam::analysis {
namespace {

// Full solve and block elimination are both backward-stable solves of a 7×7 system.
constexpr double kMethodsAgree = 1e-11;

// One complex division against a multiplication by a reciprocal.
constexpr double kDivisionRoundOff = 1e-15;
// A gap this large between the two closed-loop forms cannot be round-off.
constexpr double kFormsDiffer = 1e-3;
// Changing c_1 must visibly change T (it scales u_1) while leaving the ratios alone.
constexpr double kVisibleChange = 1e-6;

struct LoopSetup {
  lti::FrequencyResponse G;
  control::ControllerBank identical, mixed;
};

LoopSetup MakeSetup() {
  const lti::Plant plant = testing::IdealCollocatedPlant(7, 20, 0.01, 0.107);
  const double w = 2.0 * M_PI * 500.0;
  std::vector<control::ResonantLowPass> laws;
  for (int i = 0; i < 7; ++i)
    laws.push_back({-1.0, 2.0 + 0.5 * i, 0.05 + 0.02 * i, w * (1.0 + 0.03 * i)});
  return {plant.LoopResponse(lti::FrequencyGrid::LogarithmicHz(1.0, 2000.0, 2000)),
          control::ControllerBank::Identical(7, {-1.0, 4.67, 0.1, w}),
          control::ControllerBank::PerCell(laws)};
}

TEST(ClosedLoopTest, FullSolveAndBlockEliminationAgreeAtEveryFrequency) {
  const LoopSetup s = MakeSetup();
  for (const auto* bank : {&s.identical, &s.mixed}) {
    for (int j : {0, 3, 6}) {
      const Transmissibility full =
          ClosedLoopTransmissibility(s.G, *bank, j, ClosedLoopMethod::kFullSolve);
      const Transmissibility block =
          ClosedLoopTransmissibility(s.G, *bank, j, ClosedLoopMethod::kBlockElimination);
      // Entry by entry, so that a deeply attenuated ratio is held to the same relative accuracy.
      EXPECT_LT(testing::EntrywiseRelative(block.response, full.response), kMethodsAgree) << j;
      EXPECT_LT(testing::EntrywiseRelative(block.ratio, full.ratio), kMethodsAgree) << j;
    }
  }
}

TEST(ClosedLoopTest, IdenticalControllersReproduceThePapersFormula) {
  // Paper eq. trans_ratio: x_n/x_1 = e_{n−1}ᵀη/(G11 − C g12ᵀ η), η = (I + C G22)⁻¹ g21.
  const LoopSetup s = MakeSetup();
  const Transmissibility t = ClosedLoopTransmissibility(s.G, s.identical);
  for (int k = 0; k < s.G.num_frequencies(); ++k) {
    const auto G = s.G.Matrix(k);
    const std::complex<double> c = s.identical[0].Evaluate({0.0, s.G.grid()[k]});
    Eigen::MatrixXcd M = c * G.bottomRightCorner(6, 6);
    M.diagonal().array() += 1.0;
    const Eigen::VectorXcd eta = M.partialPivLu().solve(Eigen::VectorXcd(G.col(0).tail(6)));
    const std::complex<double> paper =
        eta[5] / (G(0, 0) - c * (G.row(0).tail(6).transpose().array() * eta.array()).sum());
    ASSERT_LT(std::abs(t.EndToEnd()[k] - paper), kMethodsAgree * std::abs(paper)) << "k = " << k;
  }
}

TEST(ClosedLoopTest, SatisfiesTheLoopEquationsWhereThePaperFormDoesNot) {
  const LoopSetup s = MakeSetup();
  const Transmissibility t = ClosedLoopTransmissibility(s.G, s.mixed);
  const Eigen::MatrixXcd c = s.mixed.Evaluate(s.G.grid());
  double worst_residual = 0.0, largest_gap = 0.0;
  for (int k = 0; k < s.G.num_frequencies(); ++k) {
    const Eigen::MatrixXcd G = s.G.Matrix(k);
    const Eigen::MatrixXcd C = c.row(k).transpose().asDiagonal();
    const Eigen::VectorXcd y = t.response.row(k).transpose();
    Eigen::VectorXcd d = Eigen::VectorXcd::Zero(7);
    d[0] = 1.0;
    const Eigen::VectorXcd u = d - C * y;                                      // u = d − C y
    worst_residual = std::max(worst_residual, (G * u - y).norm() / y.norm());  // y = G u
    Eigen::MatrixXcd I_CG = C * G;
    I_CG.diagonal().array() += 1.0;
    const Eigen::VectorXcd paper = I_CG.partialPivLu().solve(Eigen::VectorXcd(G.col(0)));
    largest_gap = std::max(largest_gap, (paper - y).norm() / y.norm());
  }
  EXPECT_LT(worst_residual, kMethodsAgree);
  EXPECT_GT(largest_gap, kFormsDiffer) << "(I + C G)⁻¹ G should differ when the controllers differ";
}

TEST(ClosedLoopTest, PaperFormAgreesWhenControllersAreIdentical) {
  const LoopSetup s = MakeSetup();
  const Transmissibility t = ClosedLoopTransmissibility(s.G, s.identical);
  for (int k = 0; k < s.G.num_frequencies(); k += 50) {
    const Eigen::MatrixXcd G = s.G.Matrix(k);
    const std::complex<double> c = s.identical[0].Evaluate({0.0, s.G.grid()[k]});
    Eigen::MatrixXcd I_CG = c * G;
    I_CG.diagonal().array() += 1.0;
    const Eigen::VectorXcd paper = I_CG.partialPivLu().solve(Eigen::VectorXcd(G.col(0)));
    EXPECT_LT((paper - t.response.row(k).transpose()).norm() / paper.norm(), kMethodsAgree);
  }
}

TEST(ClosedLoopTest, OpenLoopRatioIsGk1OverG11) {
  const LoopSetup s = MakeSetup();
  const Transmissibility ol = OpenLoopTransmissibility(s.G);
  for (int k = 0; k < s.G.num_frequencies(); k += 97) {
    const std::complex<double> expected = s.G(k, 4, 0) / s.G(k, 0, 0);
    EXPECT_LT(std::abs(ol.ratio(k, 4) - expected), kDivisionRoundOff * std::abs(expected));
  }
  EXPECT_EQ(ol.ratio(5, 0), 1.0);
}

TEST(ClosedLoopTest, TheExcitedCellsControllerCancelsFromTheRatios) {
  const LoopSetup s = MakeSetup();
  std::vector<control::ResonantLowPass> laws = s.mixed.laws();
  const Transmissibility a =
      ClosedLoopTransmissibility(s.G, control::ControllerBank::PerCell(laws));
  laws[0].gain *= 0.1;
  laws[0].zeta = 0.7;
  const Transmissibility b =
      ClosedLoopTransmissibility(s.G, control::ControllerBank::PerCell(laws));
  for (int k = 0; k < s.G.num_frequencies(); ++k)
    ASSERT_LT(testing::EntrywiseRelative(b.ratio.row(k), a.ratio.row(k)), kMethodsAgree);
  EXPECT_GT((b.response - a.response).cwiseAbs().maxCoeff(), kVisibleChange);
}

TEST(ClosedLoopTest, DecompositionInvertsToTheTransmissibility) {
  const LoopSetup s = MakeSetup();
  const Decomposition d = Decompose(s.G, s.identical);
  const Transmissibility t = ClosedLoopTransmissibility(s.G, s.identical);
  for (int k = 0; k < s.G.num_frequencies(); ++k)
    for (int a = 0; a < 6; ++a) {
      ASSERT_LT(std::abs(1.0 / d.D(k, a) - t.ratio(k, a + 1)),
                kMethodsAgree * std::abs(t.ratio(k, a + 1)));
      ASSERT_EQ(d.D(k, a), d.alpha(k, a) - d.c_beta(k, a));
      ASSERT_LT(std::abs(d.c_beta(k, a) - d.c[k] * d.beta(k, a)),
                kMethodsAgree * std::abs(d.c_beta(k, a)));
    }
  // Open loop (c → 0): D_k = α_k = G11/G_k1.
  const Decomposition d0 =
      Decompose(s.G, control::ControllerBank::Identical(7, {-1.0, 0.0, 0.1, 1.0}));
  EXPECT_LT(std::abs(d0.alpha(100, 2) - s.G(100, 0, 0) / s.G(100, 3, 0)),
            kMethodsAgree * std::abs(d0.alpha(100, 2)));
  // Different controllers on cells 2…n: no β_k, but D_k = α_k − (Cβ)_k still inverts.
  const Decomposition m = Decompose(s.G, s.mixed);
  EXPECT_FALSE(m.has_beta());
  EXPECT_TRUE(d.has_beta());
  const Transmissibility tm = ClosedLoopTransmissibility(s.G, s.mixed);
  for (int k = 0; k < s.G.num_frequencies(); ++k)
    for (int a = 0; a < 6; ++a)
      ASSERT_LT(std::abs(1.0 / m.D(k, a) - tm.ratio(k, a + 1)),
                kMethodsAgree * std::abs(tm.ratio(k, a + 1)));
}

TEST(ClosedLoopTest, ScalingTheCouplingTouchesOnlyTheOffDiagonalOfG22) {
  const LoopSetup s = MakeSetup();
  const lti::FrequencyResponse half = ScaleCellCoupling(s.G, 0.5);
  for (int k = 0; k < s.G.num_frequencies(); k += 11)
    for (int i = 0; i < 7; ++i)
      for (int j = 0; j < 7; ++j) {
        const bool coupling = i > 0 && j > 0 && i != j;
        ASSERT_EQ(half(k, i, j), coupling ? 0.5 * s.G(k, i, j) : s.G(k, i, j)) << i << j;
      }
  EXPECT_THROW(ScaleCellCoupling(s.G, std::nan("")), std::invalid_argument);
}

// With no coupling among cells 2…n (G22 diagonal), η_i = g21_i/(1 + c G_ii) and the
// decomposition has closed forms: α_k = G11 (1 + c G_kk)/G_k1 and
// β_k = (1 + c G_kk)/G_k1 · Σ_i G_1i G_i1/(1 + c G_ii) over i = 2…n (docs/theory.md §5).
TEST(ClosedLoopTest, DecompositionWithoutInterCellCouplingHasClosedForms) {
  const LoopSetup s = MakeSetup();
  const lti::FrequencyResponse G = ScaleCellCoupling(s.G, 0.0);
  const Decomposition d = Decompose(G, s.identical);
  double worst = 0.0;
  for (int k = 0; k < G.num_frequencies(); k += 7) {
    const std::complex<double> c = d.c[k];
    std::complex<double> sum = 0.0;
    for (int i = 1; i < 7; ++i) sum += G(k, 0, i) * G(k, i, 0) / (1.0 + c * G(k, i, i));
    for (int a = 1; a < 7; ++a) {
      const std::complex<double> scale = (1.0 + c * G(k, a, a)) / G(k, a, 0);
      const std::complex<double> alpha = G(k, 0, 0) * scale, beta = sum * scale;
      worst = std::max({worst, std::abs(d.alpha(k, a - 1) - alpha) / std::abs(alpha),
                        std::abs(d.beta(k, a - 1) - beta) / std::abs(beta)});
    }
  }
  EXPECT_LT(worst, kMethodsAgree);
}

TEST(ClosedLoopTest, RejectsBadShapes) {
  const LoopSetup s = MakeSetup();
  EXPECT_THROW(ClosedLoopTransmissibility(s.G, control::ControllerBank::Identical(3, {})),
               std::invalid_argument);
  EXPECT_THROW(ClosedLoopTransmissibility(s.G, s.identical, 7), std::invalid_argument);
  EXPECT_THROW(ClosedLoopTransmissibility(s.G, Eigen::MatrixXcd::Zero(3, 7)),
               std::invalid_argument);
  EXPECT_EQ(ClosedLoopMethodFromString(ToString(ClosedLoopMethod::kBlockElimination)),
            ClosedLoopMethod::kBlockElimination);
}

}  // namespace
}  // namespace metabeam::analysis
