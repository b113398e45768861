#include "metabeam/io/frf_csv.h"

#include <gtest/gtest.h>

#include <sstream>

namespace metabeam::io {
namespace {

TEST(FrfCsvTest, WritesAHeaderWithChannelNamesAndRoundTrippingValues) {
  lti::FrequencyResponse G(lti::FrequencyGrid::FromHz(Eigen::Vector2d(1.0, 2.5)), 2, 1, {"Va1"},
                           {"Vs1", "w_tip"});
  G.Matrix(0)(0, 0) = {0.1, -0.2};
  G.Matrix(0)(1, 0) = {1.0 / 3.0, 0.0};
  G.Matrix(1)(0, 0) = {-1e-300, 5e12};
  G.Matrix(1)(1, 0) = {2.0, 3.0};
  const std::string text = FormatFrfCsv(G);
  std::istringstream in(text);
  std::string header, row0, row1;
  std::getline(in, header);
  std::getline(in, row0);
  std::getline(in, row1);
  EXPECT_EQ(header, "f_hz,re(Vs1/Va1),im(Vs1/Va1),re(w_tip/Va1),im(w_tip/Va1)");
  EXPECT_EQ(row0.substr(0, 2), "1,");
  double f, a, b, c, d;
  char comma;
  std::istringstream r0(row0);
  r0 >> f >> comma >> a >> comma >> b >> comma >> c >> comma >> d;
  EXPECT_EQ(c, 1.0 / 3.0);
  EXPECT_EQ(b, -0.2);
  std::istringstream r1(row1);
  r1 >> f >> comma >> a >> comma >> b;
  EXPECT_EQ(f, 2.5);
  EXPECT_EQ(a, -1e-300);
  EXPECT_EQ(b, 5e12);
}

}  // namespace
}  // namespace metabeam::io
