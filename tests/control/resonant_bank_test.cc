#include "metabeam/control/resonant_bank.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include "metabeam/control/stability.h"
#include "testing/test_plants.h"

namespace metabeam::control {
namespace {

// 0.4/G^qs with G^qs exact to a few roundings.
constexpr double kRoundOff = 1e-12;

TEST(ResonantBankTest, GainsAreAFractionOfTheQuasiStaticLimitWithTheRuleSigns) {
  const lti::Plant plant = testing::IdealCollocatedPlant(3, 6, 0.01, 0.25);
  ResonantBankSpec spec;
  spec.fc_hz = 120.0;
  spec.zeta = 0.2;
  spec.gain_fraction = 0.4;
  const ControllerBank bank = MakeResonantBank(plant, spec);
  ASSERT_EQ(bank.size(), 3);
  for (int i = 0; i < 3; ++i) {
    // G_ii^qs = 0.25 exactly (test plant), so g = 0.4/0.25 up to the rounding of G(0).
    EXPECT_NEAR(bank[i].gain, 1.6, kRoundOff);
    EXPECT_EQ(bank[i].sign, -1.0);
    EXPECT_EQ(bank[i].zeta, 0.2);
    EXPECT_DOUBLE_EQ(bank[i].omega_c, 2.0 * M_PI * 120.0);
  }
}

TEST(ResonantBankTest, AbsoluteGainAndSignOverrideThePlant) {
  const lti::Plant plant = testing::IdealCollocatedPlant(2, 4, 0.01, 0.25);
  ResonantBankSpec spec;
  spec.gain = 3.0;
  spec.sign = 1.0;
  const ControllerBank bank = MakeResonantBank(plant, spec);
  EXPECT_EQ(bank[1].gain, 3.0);
  EXPECT_EQ(bank[1].sign, 1.0);
}

TEST(ResonantBankTest, PerCellGainsAndSignsOverrideTheRest) {
  const lti::Plant plant = testing::IdealCollocatedPlant(2, 4, 0.01, 0.25);
  ResonantBankSpec spec;
  spec.gains = {1.0, 2.0};
  spec.signs = {-1.0, 1.0};
  spec.sign = -1.0;  // the per-cell list wins
  const ControllerBank bank = MakeResonantBank(plant, spec);
  EXPECT_EQ(bank[0].gain, 1.0);
  EXPECT_EQ(bank[1].gain, 2.0);
  EXPECT_EQ(bank[1].sign, 1.0);
  spec.gains = {1.0, 2.0, 3.0};
  EXPECT_THROW(MakeResonantBank(plant, spec), std::invalid_argument);
}

TEST(ResonantBankTest, InvalidSpecsNameTheField) {
  const lti::Plant plant = testing::IdealCollocatedPlant(2, 4, 0.01, 0.25);
  ResonantBankSpec spec;
  spec.zeta = -1.0;
  try {
    MakeResonantBank(plant, spec);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("controller.zeta must be > 0; got -1"), std::string::npos);
  }
  spec = {};
  spec.sign = 0.5;
  EXPECT_THROW(MakeResonantBank(plant, spec), std::invalid_argument);
}

TEST(ResonantBankTest, ResolveSignsTakesTheListThenTheCommonSignThenTheRule) {
  const lti::Plant plant = testing::IdealCollocatedPlant(3, 6, 0.01, 0.25);
  ResonantBankSpec spec;
  EXPECT_EQ(ResolveSigns(plant, spec), DefaultSigns(plant));  // the rule: −sign(+0.25)
  EXPECT_EQ(ResolveSigns(plant, spec), Eigen::VectorXd::Constant(3, -1.0));
  spec.sign = 1.0;
  EXPECT_EQ(ResolveSigns(plant, spec), Eigen::VectorXd::Constant(3, 1.0));
  spec.signs = {1.0, -1.0, 1.0};
  EXPECT_EQ(ResolveSigns(plant, spec), Eigen::Vector3d(1.0, -1.0, 1.0));
  spec.signs = {1.0, -1.0};
  EXPECT_THROW(ResolveSigns(plant, spec), std::invalid_argument);
}

TEST(ResonantBankTest, PerCellDampingOverridesTheCommonOne) {
  const lti::Plant plant = testing::IdealCollocatedPlant(3, 6, 0.01, 0.25);
  ResonantBankSpec spec;
  spec.zetas = {0.05, 0.1, 0.2};
  const ControllerBank bank = MakeResonantBank(plant, spec);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(bank[i].zeta, spec.zetas[static_cast<size_t>(i)]);
  spec.zetas = {0.05, 0.1};
  EXPECT_THROW(MakeResonantBank(plant, spec), std::invalid_argument);
  spec.zetas = {0.05, 0.0, 0.2};
  EXPECT_THROW(MakeResonantBank(plant, spec), std::invalid_argument);
}

TEST(ResonantBankTest, PerCellCornerFrequenciesOverrideTheCommonOne) {
  const lti::Plant plant = testing::IdealCollocatedPlant(3, 6, 0.01, 0.25);
  ResonantBankSpec spec;
  spec.fcs_hz = {100.0, 400.0, 1600.0};
  // The geometric mean: (100 · 400 · 1600)^(1/3) = 400.
  EXPECT_NEAR(spec.ReferenceFcHz(), 400.0, 1e-12);
  const ControllerBank bank = MakeResonantBank(plant, spec);
  for (int i = 0; i < 3; ++i)
    EXPECT_DOUBLE_EQ(bank[i].omega_c, lti::kTwoPi * spec.fcs_hz[static_cast<size_t>(i)]);
  EXPECT_FALSE(bank.IsIdentical());
  spec.fcs_hz = {100.0, 400.0};
  try {
    MakeResonantBank(plant, spec);
    ADD_FAILURE() << "a list of the wrong length was taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "controller.fc_hz must have one entry per cell (3); got 2.");
  }
  spec.fcs_hz = {100.0, -1.0, 5.0};
  EXPECT_THROW(MakeResonantBank(plant, spec), std::invalid_argument);
  spec.zetas = {0.1, 0.1, 0.1};
  EXPECT_NEAR(spec.ReferenceZeta(), 0.1, 1e-15);
}

}  // namespace
}  // namespace metabeam::control
