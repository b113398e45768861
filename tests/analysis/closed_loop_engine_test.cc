#include "metabeam/analysis/closed_loop_engine.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <vector>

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

// The common-law route: per-cell gains (and signs) with one ζ and ω_c, on the eigen-structure
// of the gains' direction.

// Cell i's gain scale·shape_i and sign sign_i, one law (ζ, f_c).
control::ControllerBank Bank(const std::vector<double>& shape, const std::vector<double>& sign,
                             double scale, double zeta = 0.1, double fc_hz = 500.0) {
  std::vector<control::ResonantLowPass> laws;
  for (size_t i = 0; i < shape.size(); ++i)
    laws.push_back({sign[i], scale * shape[i], zeta, 2.0 * M_PI * fc_hz});
  return control::ControllerBank::PerCell(laws);
}

const std::vector<double> kGraded = {1.0, 1.3, 0.7, 2.5, 0.4, 1.1, 3.0};
const std::vector<double> kNegative(7, -1.0);
const std::vector<double> kMixed = {-1.0, -1.0, 1.0, -1.0, 1.0, -1.0, -1.0};

ClosedLoopEngineOptions FirstUse() {
  ClosedLoopEngineOptions o;
  o.common_law_after = 1;
  return o;
}

TEST(CommonLawRouteTest, AgreesWithTheFullSolveForGradedGainsAndMixedSigns) {
  const lti::FrequencyResponse G = Plant7();
  for (int j : {0, 3}) {
    const ClosedLoopEngine engine(G, j, FirstUse());
    Transmissibility out;
    int banks = 0;
    for (const auto& sign : {kNegative, kMixed})
      for (double scale : {0.2, 1.0, 2.5})
        for (double fc : {120.0, 500.0}) {
          const control::ControllerBank bank = Bank(kGraded, sign, scale, 0.15, fc);
          ASSERT_TRUE(bank.HasCommonLaw());
          ASSERT_FALSE(bank.IsIdentical());
          engine.Evaluate(bank, &out);
          const Transmissibility ref = ClosedLoopTransmissibility(G, bank, j);
          EXPECT_LT(WorstRowRelative(out.response, ref.response), kAgree) << scale << " " << fc;
          // Relative to each frequency's largest ratio, measured ≤ 3.6e-14.
          EXPECT_LT(WorstRowRelative(out.ratio, ref.ratio), 1e-13) << scale << " " << fc;
          // Entry by entry, measured ≤ 9e-11 (small entries near DC with j = 3, as for
          // identical controllers).
          EXPECT_LT(testing::EntrywiseRelative(out.ratio, ref.ratio), kAgreeEntrywise)
              << "j " << j << " sign " << sign[2] << " scale " << scale << " fc " << fc;
          ++banks;
        }
    // One direction per sign pattern: every scale and f_c reuses it.
    EXPECT_EQ(engine.num_common_law_builds(), 2) << banks;
  }
}

TEST(CommonLawRouteTest, EqualsThePerCellRouteItReplaces) {
  // The same engine with the route switched off is the reference for it.
  const lti::FrequencyResponse G = Plant7();
  ClosedLoopEngineOptions off;
  off.use_common_law_route = false;
  const ClosedLoopEngine fast(G, 0, FirstUse()), reference(G, 0, off);
  Transmissibility a, b;
  const control::ControllerBank bank = Bank(kGraded, kMixed, 1.7);
  fast.Evaluate(bank, &a);
  reference.Evaluate(bank, &b);
  EXPECT_EQ(fast.num_common_law_builds(), 1);
  EXPECT_EQ(reference.num_common_law_builds(), 0);
  EXPECT_LT(WorstRowRelative(a.response, b.response), kAgree);
  EXPECT_LT(testing::EntrywiseRelative(a.ratio, b.ratio), kAgreeEntrywise);
}

TEST(CommonLawRouteTest, ADirectionIsBuiltOnItsThirdUseAndThenReused) {
  const lti::FrequencyResponse G = Plant7();
  ClosedLoopEngineOptions third_use;
  third_use.common_law_after = 3;
  const ClosedLoopEngine engine(G, 0, third_use);
  Transmissibility out;
  engine.Evaluate(Bank(kGraded, kNegative, 1.0), &out);
  engine.Evaluate(Bank(kGraded, kNegative, 2.0), &out);
  EXPECT_EQ(engine.num_common_law_builds(), 0);
  // The gains scaled by 3/7: the direction differs from the first by rounding only.
  const control::ControllerBank third = Bank(kGraded, kNegative, 3.0 / 7.0);
  engine.Evaluate(third, &out);
  EXPECT_EQ(engine.num_common_law_builds(), 1);
  EXPECT_LT(testing::EntrywiseRelative(out.ratio, ClosedLoopTransmissibility(G, third).ratio),
            kAgreeEntrywise);
  for (double s : {0.1, 0.9, 4.0}) engine.Evaluate(Bank(kGraded, kNegative, s), &out);
  EXPECT_EQ(engine.num_common_law_builds(), 1);
  // Another direction is counted apart; the first stays cached while only two are in use.
  std::vector<double> other = kGraded;
  other[6] = 0.5;
  for (int i = 0; i < 3; ++i) engine.Evaluate(Bank(other, kNegative, 1.0 + i), &out);
  EXPECT_EQ(engine.num_common_law_builds(), 2);
  engine.Evaluate(Bank(kGraded, kNegative, 5.0), &out);
  EXPECT_EQ(engine.num_common_law_builds(), 2);
}

TEST(CommonLawRouteTest, BanksOutsideTheRouteTakeThePerCellRoute) {
  // A cell switched off (gain 0) or a law that differs per cell: no direction is built, and the
  // answer is the full solve's.
  const lti::FrequencyResponse G = Plant7();
  const ClosedLoopEngine engine(G, 0, FirstUse());
  std::vector<double> off = kGraded;
  off[2] = 0.0;
  std::vector<control::ResonantLowPass> laws = Bank(kGraded, kNegative, 1.0).laws();
  laws[4].zeta = 0.2;
  Transmissibility out;
  for (const control::ControllerBank& bank :
       {Bank(off, kNegative, 1.0), control::ControllerBank::PerCell(laws)}) {
    engine.Evaluate(bank, &out);
    EXPECT_LT(testing::EntrywiseRelative(out.ratio, ClosedLoopTransmissibility(G, bank).ratio),
              kAgree);
  }
  EXPECT_EQ(engine.num_common_law_builds(), 0);
  EXPECT_FALSE(control::ControllerBank::PerCell(laws).HasCommonLaw());
}

TEST(CommonLawRouteTest, OneRatioAndTheFallbackGiveTheSameAnswer) {
  const lti::FrequencyResponse G = Plant7();
  ClosedLoopEngineOptions strict = FirstUse();
  strict.max_eigenvector_condition = 1.0;  // every frequency falls back to LU
  for (const ClosedLoopEngineOptions& options : {FirstUse(), strict}) {
    const ClosedLoopEngine engine(G, 2, options);
    const control::ControllerBank bank = Bank(kGraded, kMixed, 0.8);
    const Transmissibility ref = ClosedLoopTransmissibility(G, bank, 2);
    Transmissibility all;
    engine.Evaluate(bank, &all);
    // Relative to each frequency's largest ratio. Entry by entry this mixed-sign bank with j = 3
    // reaches 2.8e-10 on ratios 1e-5 below x_j near DC: the eigen route's error is that of its
    // largest terms (~10ε of the row), as the header says.
    EXPECT_LT(WorstRowRelative(all.ratio, ref.ratio), 1e-13);
    Eigen::VectorXcd one;
    for (int k = 0; k < 7; ++k) {
      engine.EvaluateRatio(bank, k, &one);
      EXPECT_LT(testing::EntrywiseRelative(one, all.ratio.col(k)), 1e-13) << k;
    }
  }
}

TEST(CommonLawRouteTest, ManyBanksInParallelShareOneDirection) {
  // A gain line of 64 settings on 2 threads, the first few by the per-cell route and the rest
  // by the direction built on its 8th use: every result agrees with the full solve, and the
  // direction is built once.
  const lti::FrequencyResponse G = Plant7();
  ClosedLoopEngineOptions options;
  options.common_law_after = 8;
  const ClosedLoopEngine engine(G, 0, options);
  std::vector<control::ControllerBank> banks;
  for (int s = 0; s < 64; ++s) banks.push_back(Bank(kGraded, kNegative, 0.1 + 0.05 * s));
  const std::vector<Transmissibility> many = engine.EvaluateMany(banks, 2);
  EXPECT_EQ(engine.num_common_law_builds(), 1);
  for (size_t s = 0; s < banks.size(); s += 7) {
    const Transmissibility ref = ClosedLoopTransmissibility(G, banks[s]);
    EXPECT_LT(testing::EntrywiseRelative(many[s].ratio, ref.ratio), kAgreeEntrywise) << s;
  }
  // Copies share the cache (they have the same G).
  const ClosedLoopEngine copy = engine;
  Transmissibility out;
  copy.Evaluate(banks[5], &out);
  EXPECT_EQ(copy.num_common_law_builds(), 1);
}

TEST(CommonLawRouteTest, ASmallGainOnTheExcitedCellTakesThePerCellRoute) {
  // The route divides by the excited cell's share of the gains: below 1% the bank is solved by
  // the per-cell route, to its own accuracy, and no direction is built.
  const lti::FrequencyResponse G = Plant7();
  const ClosedLoopEngine engine(G, 0, FirstUse());
  std::vector<double> shape = kGraded;
  shape[0] = 1e-6;
  const control::ControllerBank bank = Bank(shape, kNegative, 2.0);
  Transmissibility out;
  engine.Evaluate(bank, &out);
  EXPECT_EQ(engine.num_common_law_builds(), 0);
  EXPECT_LT(testing::EntrywiseRelative(out.ratio, ClosedLoopTransmissibility(G, bank).ratio),
            kAgree);
  // A small gain elsewhere is harmless: the route is taken.
  shape = kGraded;
  shape[3] = 1e-6;
  const control::ControllerBank elsewhere = Bank(shape, kNegative, 2.0);
  engine.Evaluate(elsewhere, &out);
  EXPECT_EQ(engine.num_common_law_builds(), 1);
  EXPECT_LT(WorstRowRelative(out.ratio, ClosedLoopTransmissibility(G, elsewhere).ratio), 1e-13);
}

TEST(CommonLawRouteTest, OneOffBanksDoNotEvictABuiltDirection) {
  // A search that alternates a nominal direction with perturbed ones used once each keeps the
  // nominal one's structure: a new direction replaces a slot without one first.
  const lti::FrequencyResponse G = Plant7();
  ClosedLoopEngineOptions options;
  options.common_law_after = 3;
  const ClosedLoopEngine engine(G, 0, options);
  Transmissibility out;
  for (int i = 0; i < 3; ++i) engine.Evaluate(Bank(kGraded, kNegative, 1.0 + i), &out);
  ASSERT_EQ(engine.num_common_law_builds(), 1);
  for (int round = 0; round < 10; ++round) {
    std::vector<double> perturbed = kGraded;
    perturbed[round % 7] *= 1.1 + 0.01 * round;
    engine.Evaluate(Bank(perturbed, kNegative, 1.0), &out);
    engine.Evaluate(Bank(kGraded, kNegative, 0.5), &out);
  }
  EXPECT_EQ(engine.num_common_law_builds(), 1);
  // Three directions in heavy use: each is built once it is used often enough, and the two
  // most recently used stay built.
  std::vector<double> second = kGraded, third = kGraded;
  second[1] = 2.0;
  third[2] = 2.0;
  for (int i = 0; i < 3; ++i) {
    engine.Evaluate(Bank(second, kNegative, 1.0), &out);
    engine.Evaluate(Bank(third, kNegative, 1.0), &out);
  }
  EXPECT_EQ(engine.num_common_law_builds(), 3);
  engine.Evaluate(Bank(second, kNegative, 2.0), &out);
  engine.Evaluate(Bank(third, kNegative, 2.0), &out);
  EXPECT_EQ(engine.num_common_law_builds(), 3);
}

TEST(CommonLawRouteTest, RejectsAnInvalidOption) {
  ClosedLoopEngineOptions o;
  o.common_law_after = 0;
  EXPECT_THROW(o.Validate(), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::analysis
