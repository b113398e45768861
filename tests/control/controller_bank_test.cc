#include "metabeam/control/controller_bank.h"

#include <gtest/gtest.h>

#include "metabeam/lti/frequency_evaluation.h"

namespace metabeam::control {
namespace {

// Two ways to divide by the same second-order denominator: a few ulps.
constexpr double kDivisionRoundOff = 1e-15;
// The 6-state realization evaluated by a Hessenberg solve against the direct formula.
constexpr double kRealizationTol = 1e-12;

ControllerBank Mixed() {
  return ControllerBank::PerCell(
      {{-1.0, 1.0, 0.1, 100.0}, {-1.0, 2.0, 0.2, 100.0}, {1.0, 0.5, 0.1, 150.0}});
}

TEST(ControllerBankTest, IdenticalBankRepeatsOneLaw) {
  const ControllerBank bank = ControllerBank::Identical(4, {-1.0, 2.0, 0.1, 50.0});
  EXPECT_EQ(bank.size(), 4);
  EXPECT_TRUE(bank.IsIdentical());
  EXPECT_FALSE(Mixed().IsIdentical());
  EXPECT_THROW(ControllerBank::Identical(0, {}), std::invalid_argument);
}

TEST(ControllerBankTest, PerCellValidationNamesTheCell) {
  try {
    ControllerBank::PerCell({{-1.0, 1.0, 0.1, 1.0}, {-1.0, 1.0, -0.1, 1.0}});
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cell 2"), std::string::npos) << e.what();
  }
}

TEST(ControllerBankTest, ResponseIsDiagonalAndMatchesEachLaw) {
  const ControllerBank bank = Mixed();
  const lti::FrequencyGrid grid = lti::FrequencyGrid::Linear(0.0, 300.0, 31);
  const Eigen::MatrixXcd c = bank.Evaluate(grid);
  const lti::FrequencyResponse cube = bank.FrequencyResponse(grid);
  for (int k = 0; k < grid.size(); ++k) {
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(c(k, i), bank[i].EvaluateAt(grid[k]));
      EXPECT_LT(std::abs(c(k, i) - bank[i].Evaluate({0.0, grid[k]})),
                kDivisionRoundOff * std::abs(c(k, i)));
      for (int j = 0; j < 3; ++j) EXPECT_EQ(cube(k, i, j), i == j ? c(k, i) : 0.0);
    }
  }
}

TEST(ControllerBankTest, StateSpaceRealizationIsTheDiagonalBank) {
  const ControllerBank bank = Mixed();
  const lti::FrequencyGrid grid = lti::FrequencyGrid::Logarithmic(1.0, 1000.0, 40);
  const lti::FrequencyResponse ss = lti::EvaluateFrequencyResponse(bank.ToStateSpace(), grid);
  const lti::FrequencyResponse direct = bank.FrequencyResponse(grid);
  for (int k = 0; k < grid.size(); ++k)
    EXPECT_LT((ss.Matrix(k) - direct.Matrix(k)).cwiseAbs().maxCoeff(),
              kRealizationTol * direct.Matrix(k).cwiseAbs().maxCoeff());
  EXPECT_EQ(bank.WithGainScaled(3.0)[1].gain, 6.0);
}

TEST(ControllerBankTest, GainDirectionIsSharedByEveryScaleOfTheGains) {
  const ControllerBank bank = ControllerBank::PerCell(
      {{-1.0, 2.0, 0.1, 3000.0}, {1.0, 0.5, 0.1, 3000.0}, {-1.0, 4.0, 0.1, 3000.0}});
  double largest = 0.0;
  const std::vector<double> d = bank.GainDirection(&largest);
  EXPECT_EQ(largest, 4.0);
  EXPECT_EQ(d, (std::vector<double>{-0.5, 0.125, -1.0}));
  double scaled_largest = 0.0;
  const std::vector<double> scaled = bank.WithGainScaled(3.0 / 7.0).GainDirection(&scaled_largest);
  EXPECT_DOUBLE_EQ(scaled_largest, 12.0 / 7.0);
  EXPECT_TRUE(SameGainDirection(d, scaled));
  // Another ratio, another sign or another length is another direction.
  EXPECT_FALSE(SameGainDirection(d, {-0.5, 0.126, -1.0}));
  EXPECT_FALSE(SameGainDirection(d, {-0.5, -0.125, -1.0}));
  EXPECT_FALSE(SameGainDirection(d, {-0.5, 0.125}));
  // Every gain 0: no direction (all zeros) and ‖d‖∞ = 0.
  EXPECT_EQ(bank.WithGainScaled(0.0).GainDirection(&largest), (std::vector<double>{0.0, 0.0, 0.0}));
  EXPECT_EQ(largest, 0.0);
}

}  // namespace
}  // namespace metabeam::control
