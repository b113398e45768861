#include "metabeam/analysis/design_analysis.h"

#include <gtest/gtest.h>

#include "testing/test_plants.h"

namespace metabeam::analysis {
namespace {

// The bisection stops at a 1e-10 bracket; eigenvalue round-off moves it by far less than this.
constexpr double kLimitTol = 1e-6;

TEST(DesignAnalysisTest, StableDesignGetsItsResponseAndSummary) {
  const lti::Plant plant = testing::IdealCollocatedPlant(7, 20, 0.01, 0.107);
  const control::ControllerBank bank =
      control::ControllerBank::Identical(7, {-1.0, 0.5 / 0.107, 0.1, 2.0 * M_PI * 500.0});
  DesignAnalysisOptions options;
  options.grid = lti::FrequencyGrid::LogarithmicHz(1.0, 2000.0, 800);
  const DesignAnalysis d = AnalyzeDesign(plant, bank, options);
  ASSERT_TRUE(d.stability.stable);
  ASSERT_TRUE(d.has_response);
  // The gains are half the limit 1/g0 (bisection bracket 1e-10, eigenvalue round-off below 1e-6).
  EXPECT_NEAR(d.limit.scale_limit, 2.0, kLimitTol);
  // The pieces are those of the underlying functions.
  const Eigen::VectorXd att = AttenuationDb(d.open_loop.EndToEnd(), d.closed_loop.EndToEnd());
  EXPECT_EQ(att, d.attenuation_db);
  double deepest = 0.0;
  const Eigen::VectorXd f = options.grid.hz();
  for (Eigen::Index k = 0; k < f.size(); ++k)
    if (f[k] >= 0.85 * 500.0 && f[k] <= 1.3 * 500.0) deepest = std::min(deepest, att[k]);
  EXPECT_EQ(d.summary.depth_db, deepest);
  EXPECT_LT(d.summary.depth_db, -10.0);  // a controller at half its limit attenuates near f_c
  EXPECT_GE(d.summary.f_depth_hz, 0.85 * 500.0);
  EXPECT_LE(d.summary.f_depth_hz, 1.3 * 500.0);
}

TEST(DesignAnalysisTest, UnstableDesignHasNoResponse) {
  const lti::Plant plant = testing::IdealCollocatedPlant(3, 6, 0.01, 0.2);
  const control::ControllerBank bank =
      control::ControllerBank::Identical(3, {-1.0, 10.0, 0.1, 2.0 * M_PI * 100.0});
  DesignAnalysisOptions options;
  options.fc_hz = 100.0;
  const DesignAnalysis d = AnalyzeDesign(plant, bank, options);
  EXPECT_FALSE(d.stability.stable);
  EXPECT_FALSE(d.has_response);
  EXPECT_EQ(d.attenuation_db.size(), 0);
  options.excitation = 3;
  EXPECT_THROW(AnalyzeDesign(plant, bank, options), std::invalid_argument);
  options.excitation = 2;  // the last cell: x_3/x_3 ≡ 1 is no end-to-end ratio
  EXPECT_THROW(AnalyzeDesign(plant, bank, options), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::analysis
