#include "metabeam/lti/frequency_response.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace metabeam::lti {
namespace {

// A logarithm or an arg() of an exactly built value: a few ulps.
constexpr double kResponseRoundOff = 1e-13;

FrequencyResponse Filled() {
  FrequencyResponse h(FrequencyGrid::Linear(1.0, 4.0, 4), 2, 3);
  for (int k = 0; k < 4; ++k)
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 3; ++j) h(k, i, j) = {100.0 * k + 10.0 * i + j, -1.0 * k};
  return h;
}

TEST(FrequencyResponseTest, MatrixViewAndElementAccessAgree) {
  const FrequencyResponse h = Filled();
  EXPECT_EQ(h.Matrix(2)(1, 2), h(2, 1, 2));
  EXPECT_EQ(h(2, 1, 2), std::complex<double>(212.0, -2.0));
  EXPECT_EQ(h.Channel(1, 2)[3], std::complex<double>(312.0, -3.0));
  EXPECT_EQ(h.Channel("y2", "u3")[3], h(3, 1, 2));
  EXPECT_THROW(h.Channel(2, 0), std::invalid_argument);
  EXPECT_THROW(h.Channel("y9", "u1"), std::invalid_argument);
}

TEST(FrequencyResponseTest, SelectReordersChannelsAndNames) {
  const FrequencyResponse s = Filled().Select({1}, {2, 0});
  EXPECT_EQ(s.num_outputs(), 1);
  EXPECT_EQ(s.num_inputs(), 2);
  EXPECT_EQ(s(1, 0, 0), std::complex<double>(112.0, -1.0));
  EXPECT_EQ(s(1, 0, 1), std::complex<double>(110.0, -1.0));
  EXPECT_EQ(s.input_names(), (std::vector<std::string>{"u3", "u1"}));
  EXPECT_THROW(Filled().Select({3}, {0}), std::invalid_argument);
  EXPECT_THROW(Filled().Select({0}, {3}), std::invalid_argument);
  // No outputs at all is a valid (empty) selection.
  const FrequencyResponse none = Filled().Select({}, {1});
  EXPECT_EQ(none.num_outputs(), 0);
  EXPECT_EQ(none.input_names(), std::vector<std::string>{"u2"});
}

TEST(FrequencyResponseTest, MagnitudeAndPhaseViews) {
  FrequencyResponse h(FrequencyGrid::Linear(1.0, 8.0, 8), 1, 1);
  // A phase that winds down by 1 rad per point: unwrapping must remove the 2π jumps.
  for (int k = 0; k < 8; ++k) h(k, 0, 0) = std::polar(10.0, -1.0 * k);
  EXPECT_DOUBLE_EQ(h.Magnitude(0, 0)[5], 10.0);
  EXPECT_NEAR(h.MagnitudeDb(0, 0)[5], 20.0, kResponseRoundOff);
  const Eigen::VectorXd unwrapped = h.PhaseRad(0, 0, true);
  for (int k = 0; k < 8; ++k) EXPECT_NEAR(unwrapped[k], -1.0 * k, kResponseRoundOff * 10.0);
  EXPECT_LE(h.PhaseRad(0, 0).maxCoeff(), std::numbers::pi);
}

}  // namespace
}  // namespace metabeam::lti
