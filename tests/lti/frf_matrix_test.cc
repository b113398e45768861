#include "metabeam/lti/frf_matrix.h"

#include <gtest/gtest.h>

#include <limits>

namespace metabeam::lti {
namespace {

FrfMatrix TwoByOne() {
  FrfMatrix m;
  Eigen::Vector3d f(10.0, 20.0, 40.0);
  m.response = FrequencyResponse(FrequencyGrid::FromHz(f), 2, 1, {"F"}, {"a1", "a2"});
  m.outputs = {{"a1", 1, 3, "m/s^2"}, {"a2", 2, 3, "m/s^2"}};
  m.inputs = {{"F", 1, 3, "N"}};
  return m;
}

TEST(FrfMatrixTest, FunctionTypesRoundTripThroughTheirNames) {
  for (FunctionType t :
       {FunctionType::kFrf, FunctionType::kTransmissibility, FunctionType::kCrossSpectrum,
        FunctionType::kAutoSpectrum, FunctionType::kPsd, FunctionType::kCoherence,
        FunctionType::kTimeResponse}) {
    EXPECT_EQ(FunctionTypeFromString(ToString(t)), t);
  }
  EXPECT_THROW(FunctionTypeFromString("impulse"), std::invalid_argument);
}

TEST(FrfMatrixTest, ValidateChecksShapeAbscissaAndValues) {
  FrfMatrix m = TwoByOne();
  EXPECT_NO_THROW(m.Validate());
  m.inputs.push_back({"G", 2, 3, "N"});
  EXPECT_THROW(m.Validate(), std::invalid_argument);
  m = TwoByOne();
  m.response(1, 0, 0) = {std::numeric_limits<double>::quiet_NaN(), 0.0};
  try {
    m.Validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("entry (1, 1) at 20 Hz"), std::string::npos) << e.what();
  }
}

TEST(FrfMatrixTest, SelectChannelsKeepsTheNamedSubMatrixInTheGivenOrder) {
  FrfMatrix m = TwoByOne();
  m.response(0, 0, 0) = {1.0, 2.0};
  m.response(0, 1, 0) = {3.0, 4.0};
  const FrfMatrix s = SelectChannels(m, {"a2"}, {});
  ASSERT_EQ(s.outputs.size(), 1u);
  EXPECT_EQ(s.outputs[0].name, "a2");
  EXPECT_EQ(s.outputs[0].node, 2);
  EXPECT_EQ(s.response(0, 0, 0), std::complex<double>(3.0, 4.0));
  EXPECT_EQ(s.response.output_names()[0], "a2");
  EXPECT_NO_THROW(s.Validate());
  try {
    SelectChannels(m, {"a3"}, {});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no output named 'a3'; the outputs are: a1, a2"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(SelectChannels(m, {"a1", "a1"}, {}), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::lti
