#include "metabeam/io/frf_data.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <type_traits>

namespace metabeam::io {
namespace {

// The readers' and writers' names are the lti types themselves, not copies of them.
static_assert(std::is_same_v<FrfMatrix, lti::FrfMatrix>);
static_assert(std::is_same_v<ChannelInfo, lti::ChannelInfo>);
static_assert(std::is_same_v<FunctionType, lti::FunctionType>);

TEST(FrfDataTest, TheIoNamesCallTheLtiFunctions) {
  EXPECT_STREQ(io::ToString(FunctionType::kPsd), "psd");
  EXPECT_EQ(io::FunctionTypeFromString("coherence"), FunctionType::kCoherence);
  EXPECT_THROW(io::FunctionTypeFromString("impulse"), std::invalid_argument);

  FrfMatrix m;
  Eigen::Vector2d f(1.0, 2.0);
  m.response = lti::FrequencyResponse(lti::FrequencyGrid::FromHz(f), 2, 1, {"F"}, {"a1", "a2"});
  m.outputs = {{"a1", 1, 3, "m/s^2"}, {"a2", 2, 3, "m/s^2"}};
  m.inputs = {{"F", 1, 3, "N"}};
  m.response(1, 1, 0) = {5.0, -1.0};
  const FrfMatrix s = io::SelectChannels(m, {"a2"}, {});
  ASSERT_EQ(s.outputs.size(), 1u);
  EXPECT_EQ(s.response(1, 0, 0), std::complex<double>(5.0, -1.0));
}

}  // namespace
}  // namespace metabeam::io
