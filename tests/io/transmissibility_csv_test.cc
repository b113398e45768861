#include "metabeam/io/transmissibility_csv.h"

#include <gtest/gtest.h>

#include <sstream>

#include "testing/test_plants.h"

namespace metabeam::io {
namespace {

TEST(TransmissibilityCsvTest, RowsRoundTripTheRatios) {
  const lti::FrequencyResponse G = testing::IdealCollocatedPlant(3, 5, 0.01, 0.2)
                                       .LoopResponse(lti::FrequencyGrid::LinearHz(10.0, 100.0, 4));
  const auto ol = analysis::OpenLoopTransmissibility(G);
  const auto cl = analysis::ClosedLoopTransmissibility(
      G, control::ControllerBank::Identical(3, {-1.0, 2.0, 0.1, 300.0}));
  std::istringstream csv(FormatTransmissibilityCsv(ol, cl, 2));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "f_hz,ol_re,ol_im,cl_re,cl_im");
  int row = 0;
  while (std::getline(csv, line)) {
    std::vector<double> v;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) v.push_back(std::stod(x));
    ASSERT_EQ(v.size(), 5u);
    EXPECT_EQ(v[0], ol.grid.hz()[row]);  // 17 digits round-trip exactly
    EXPECT_EQ(v[3], cl.ratio(row, 2).real());
    EXPECT_EQ(v[2], ol.ratio(row, 2).imag());
    ++row;
  }
  EXPECT_EQ(row, 4);
  EXPECT_THROW(FormatTransmissibilityCsv(ol, cl, 3), std::invalid_argument);
  const auto other = analysis::OpenLoopTransmissibility(
      testing::IdealCollocatedPlant(3, 5, 0.01, 0.2)
          .LoopResponse(lti::FrequencyGrid::LinearHz(10.0, 100.0, 7)));
  EXPECT_THROW(FormatTransmissibilityCsv(other, cl, 2), std::invalid_argument);  // another grid
}

}  // namespace
}  // namespace metabeam::io
