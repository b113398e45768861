#pragma once
// Sample data and comparisons of measured FRF matrices, shared by the tests of the FRF readers
// and writers.

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "metabeam/io/frf_data.h"

namespace metabeam::testing {

// The response of the round trips: 2 outputs × 3 inputs (Va1, Va2, F) on an uneven six-point
// grid, every entry distinct and none a short decimal, and entry (5, 1, 2) = −1e-300 + 5e12 j,
// whose parts are at the ends of the double range.
inline lti::FrequencyResponse SampleResponse(const std::string& output0,
                                             const std::string& output1) {
  Eigen::VectorXd f_hz(6);
  f_hz << 0.5, 1.25, 7.0, 7.1, 100.0 / 3.0, 1234.5678;
  lti::FrequencyResponse G(lti::FrequencyGrid::FromHz(f_hz), 2, 3, {"Va1", "Va2", "F"},
                           {output0, output1});
  for (int k = 0; k < 6; ++k) {
    for (int i = 0; i < 2; ++i) {
      for (int j = 0; j < 3; ++j) {
        G(k, i, j) = {std::sin(1.0 + i + 3.0 * j + 7.0 * k) * 1e3,
                      1.0 / (3.0 + i + 2.0 * j + 0.1 * k)};
      }
    }
  }
  G(5, 1, 2) = {-1e-300, 5e12};
  return G;
}

// Names, node and direction ids and units, channel by channel.
inline void ExpectSameChannels(const std::vector<io::ChannelInfo>& a,
                               const std::vector<io::ChannelInfo>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t c = 0; c < a.size(); ++c) {
    EXPECT_EQ(a[c].name, b[c].name) << c;
    EXPECT_EQ(a[c].node, b[c].node) << c;
    EXPECT_EQ(a[c].direction, b[c].direction) << c;
    EXPECT_EQ(a[c].unit, b[c].unit) << c;
  }
}

// Equal bit for bit: every comparison is == (and −0 is told from +0 by its sign).
inline void ExpectIdentical(const io::FrfMatrix& a, const io::FrfMatrix& b) {
  ASSERT_EQ(a.response.num_outputs(), b.response.num_outputs());
  ASSERT_EQ(a.response.num_inputs(), b.response.num_inputs());
  ASSERT_EQ(a.response.num_frequencies(), b.response.num_frequencies());
  const Eigen::VectorXd fa = a.response.grid().hz(), fb = b.response.grid().hz();
  for (int k = 0; k < a.response.num_frequencies(); ++k) {
    EXPECT_EQ(a.response.grid()[k], b.response.grid()[k]) << k;
    EXPECT_EQ(fa[k], fb[k]) << k;
  }
  for (size_t e = 0; e < a.response.data().size(); ++e) {
    EXPECT_EQ(a.response.data()[e], b.response.data()[e]) << e;
    EXPECT_EQ(std::signbit(a.response.data()[e].imag()), std::signbit(b.response.data()[e].imag()))
        << e;
  }
  EXPECT_EQ(a.response.input_names(), b.response.input_names());
  EXPECT_EQ(a.response.output_names(), b.response.output_names());
  ExpectSameChannels(a.outputs, b.outputs);
  ExpectSameChannels(a.inputs, b.inputs);
  EXPECT_EQ(a.function, b.function);
}

}  // namespace metabeam::testing
