#include "metabeam/lti/frequency_grid.h"

#include <gtest/gtest.h>

#include <cmath>

namespace metabeam::lti {
namespace {

// exp/log and the 2π conversion round a few times; relative to the value.
constexpr double kRoundOff = 1e-14;

TEST(FrequencyGridTest, LinearGridHitsBothEndsEvenly) {
  const FrequencyGrid g = FrequencyGrid::Linear(0.0, 10.0, 11);
  ASSERT_EQ(g.size(), 11);
  for (int k = 0; k < 11; ++k) EXPECT_DOUBLE_EQ(g[k], k);
}

TEST(FrequencyGridTest, LogGridHasConstantRatioAndExactEnds) {
  const FrequencyGrid g = FrequencyGrid::LogarithmicHz(1.0, 1000.0, 4);
  EXPECT_EQ(g[0], kTwoPi * 1.0);
  EXPECT_EQ(g[3], kTwoPi * 1000.0);
  EXPECT_NEAR(g.hz()[1], 10.0, kRoundOff * 10.0);
  EXPECT_NEAR(g.hz()[2], 100.0, kRoundOff * 100.0);
}

TEST(FrequencyGridTest, HzHelpersConvertWithTwoPi) {
  Eigen::VectorXd f(2);
  f << 1.0, 2.5;
  const FrequencyGrid g = FrequencyGrid::FromHz(f);
  EXPECT_DOUBLE_EQ(g[1], 2.5 * kTwoPi);
  EXPECT_DOUBLE_EQ(g.hz()[1], 2.5);
}

TEST(FrequencyGridTest, RejectsBadGrids) {
  EXPECT_THROW(FrequencyGrid::Linear(5.0, 1.0, 10), std::invalid_argument);
  EXPECT_THROW(FrequencyGrid::Logarithmic(0.0, 1.0, 10), std::invalid_argument);
  EXPECT_THROW(FrequencyGrid::Logarithmic(1.0, 2.0, 1), std::invalid_argument);
  Eigen::VectorXd w(3);
  w << 1.0, 1.0, 2.0;
  EXPECT_THROW(FrequencyGrid{w}, std::invalid_argument);
  w << -1.0, 1.0, 2.0;
  EXPECT_THROW(FrequencyGrid{w}, std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::lti
