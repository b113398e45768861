#include "metabeam/control/resonant_low_pass.h"

#include <gtest/gtest.h>

namespace metabeam::control {
namespace {

// One complex division versus another: a few ulps of the value.
constexpr double kLawDivisionRoundOff = 1e-14;
// A 2-state realization solved by LU, relative to the value.
constexpr double kLawRealizationTol = 1e-13;

TEST(ResonantLowPassTest, MatchesItsClosedFormAtDcAndAtTheTarget) {
  const ResonantLowPass c{-1.0, 3.0, 0.1, 2000.0};
  EXPECT_EQ(c.Evaluate({0.0, 0.0}), std::complex<double>(-3.0, 0.0));
  EXPECT_EQ(c.DcGain(), -3.0);
  // At ω = ω_c: σ g/(2jζ).
  const std::complex<double> at_target = c.Evaluate({0.0, 2000.0});
  const std::complex<double> expected = -3.0 / std::complex<double>(0.0, 0.2);
  EXPECT_LT(std::abs(at_target - expected), kLawDivisionRoundOff * std::abs(expected));
}

TEST(ResonantLowPassTest, StateSpaceRealizationHasTheSameResponse) {
  const ResonantLowPass c{1.0, 0.7, 0.05, 300.0};
  const lti::StateSpace ss = c.ToStateSpace();
  for (double w : {0.0, 10.0, 299.0, 300.0, 5000.0}) {
    const std::complex<double> s(0.0, w);
    EXPECT_LT(std::abs(ss.Evaluate(s)(0, 0) - c.Evaluate(s)),
              kLawRealizationTol * std::abs(c.Evaluate(s)));
  }
}

TEST(ResonantLowPassTest, FastImaginaryAxisEvaluationMatchesTheComplexOne) {
  const ResonantLowPass c{-1.0, 4.0, 0.02, 3000.0};
  for (double w : {0.0, 1.0, 2999.0, 3000.0, 3001.0, 1e6}) {
    const std::complex<double> ref = c.Evaluate({0.0, w});
    EXPECT_LT(std::abs(c.EvaluateAt(w) - ref), kLawDivisionRoundOff * std::abs(ref))
        << "at ω = " << w;
  }
}

TEST(ResonantLowPassTest, ValidateNamesTheBadField) {
  auto message = [](const ResonantLowPass& c) {
    try {
      c.Validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message({0.5, 1.0, 0.1, 1.0}).find("sign"), std::string::npos);
  EXPECT_NE(message({1.0, -1.0, 0.1, 1.0}).find("gain"), std::string::npos);
  EXPECT_NE(message({1.0, 1.0, 0.0, 1.0}).find("zeta"), std::string::npos);
  EXPECT_NE(message({1.0, 1.0, 0.1, -5.0}).find("omega_c"), std::string::npos);
  EXPECT_EQ(message({1.0, 0.0, 0.1, 1.0}), "");
}

}  // namespace
}  // namespace metabeam::control
