#include "metabeam/control/loop_plant.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "metabeam/control/resonant_bank.h"
#include "testing/errors.h"
#include "testing/seed_twin.h"

namespace metabeam::control {
namespace {

// `f` throws std::invalid_argument whose message holds every one of `parts`.
void ExpectLoopRefused(const std::function<void()>& f, const std::vector<std::string>& parts) {
  const std::string message = testing::InvalidArgumentMessage(f);
  for (const std::string& part : parts) EXPECT_NE(message.find(part), std::string::npos) << message;
}

// The seed twin's loop on the grid a rig would measure it on (3000 log points), known only by
// its response, with the twin's G^qs.
const lti::FrequencyResponse& MeasuredSeedLoop() {
  static const lti::FrequencyResponse loop =
      testing::SeedTwin().plant.LoopResponse(lti::FrequencyGrid::LogarithmicHz(0.01, 2e4, 3000));
  return loop;
}

LoopPlant MeasuredSeed() {
  return LoopPlant::Measured(MeasuredSeedLoop(), testing::SeedTwin().plant.QuasiStaticLoopGain(),
                             {}, "seed.uff");
}

ControllerBank LoopSeedBank(double fc_hz, double gain = 1.0) {
  const Eigen::VectorXd sign = DefaultSigns(testing::SeedTwin().plant);
  std::vector<ResonantLowPass> laws;
  for (int i = 0; i < sign.size(); ++i) laws.push_back({sign[i], gain, 0.1, lti::kTwoPi * fc_hz});
  return ControllerBank::PerCell(laws);
}

TEST(LoopPlantTest, AStateSpacePlantKeepsTheEigenvalueRoute) {
  const LoopPlant plant(testing::SeedTwin().plant);
  ASSERT_TRUE(plant.has_state_space());
  const ControllerBank bank = LoopSeedBank(500.0);
  const StabilityReport report = AnalyzeStability(plant, bank);
  EXPECT_EQ(report.method, "eigenvalues");
  EXPECT_GT(report.poles.size(), 0);
  const GainLimit limit = FindGainLimit(plant, bank);
  ASSERT_EQ(limit.status, GainLimitStatus::kFound);
  EXPECT_EQ(limit.method, "eigenvalues");
  // The crossing is where a pole reaches the axis: a frequency inside the structure's band.
  EXPECT_GT(limit.crossing_hz, 1.0);
  EXPECT_LT(limit.crossing_hz, 2000.0);
}

TEST(LoopPlantTest, TheMeasuredRouteAgreesWithTheEigenvalueRouteOnTheTwinAtTheSeedTargets) {
  const LoopPlant measured = MeasuredSeed();
  ASSERT_FALSE(measured.has_state_space());
  EXPECT_EQ(measured.num_cells(), 7);
  for (double fc : {500.0, 250.0, 120.0, 40.0}) {
    const ControllerBank bank = LoopSeedBank(fc);
    const GainLimit eigen = FindGainLimit(testing::SeedTwin().plant, bank);
    const GainLimit data = FindGainLimit(measured, bank);
    ASSERT_EQ(eigen.status, GainLimitStatus::kFound);
    ASSERT_EQ(data.status, GainLimitStatus::kFound) << data.reason;
    EXPECT_EQ(data.method, "nyquist");
    EXPECT_NEAR(data.scale_limit / eigen.scale_limit, 1.0, 0.005) << "f_c = " << fc;
    // The same crossing, seen from the poles and from the loci.
    EXPECT_NEAR(data.crossing_hz / eigen.crossing_hz, 1.0, 0.02) << "f_c = " << fc;
    // Below and above the limit, both routes give the same verdict.
    for (double fraction : {0.9, 1.1}) {
      const ControllerBank scaled = bank.WithGainScaled(fraction * eigen.scale_limit);
      const StabilityReport e = AnalyzeStability(testing::SeedTwin().plant, scaled);
      const StabilityReport d = AnalyzeStability(measured, scaled);
      EXPECT_TRUE(d.decided) << d.reason;
      EXPECT_EQ(d.method, "nyquist");
      EXPECT_EQ(d.stable, e.stable) << "f_c = " << fc << ", " << fraction << " of the limit";
    }
  }
}

TEST(LoopPlantTest, CachedLociGiveTheDirectRoutesVerdictAndLimit) {
  const LoopPlant measured = MeasuredSeed();
  // Identical laws, one cell off, and unequal gains: each a gain direction of its own.
  std::vector<ControllerBank> banks = {LoopSeedBank(250.0)};
  std::vector<ResonantLowPass> laws = LoopSeedBank(250.0).laws();
  laws[3].gain = 0.0;
  banks.push_back(ControllerBank::PerCell(laws));
  laws[3].gain = 2.0;
  laws[5].gain = 0.5;
  banks.push_back(ControllerBank::PerCell(laws));
  for (const ControllerBank& bank : banks) {
    const auto cached = measured.LoopEigenvalues(bank);
    ASSERT_TRUE(cached);
    const NyquistGainLimit direct = FindNyquistGainLimit(MeasuredSeedLoop(), bank);
    const NyquistGainLimit fast = FindNyquistGainLimit(MeasuredSeedLoop(), bank, {}, cached.get());
    ASSERT_EQ(direct.status, NyquistLimitStatus::kFound);
    ASSERT_EQ(fast.status, NyquistLimitStatus::kFound);
    EXPECT_NEAR(fast.scale_limit / direct.scale_limit, 1.0, 1e-9);
    // A second call finds the direction in the cache: the same values.
    const auto again = measured.LoopEigenvalues(bank.WithGainScaled(3.0));
    ASSERT_TRUE(again);
    EXPECT_LT((*again - 3.0 * *cached).cwiseAbs().maxCoeff(),
              1e-12 * cached->cwiseAbs().maxCoeff());
    const NyquistReport verdict = NyquistStability(
        MeasuredSeedLoop(), bank.WithGainScaled(0.5 * direct.scale_limit), {}, nullptr);
    EXPECT_TRUE(AnalyzeStability(measured, bank.WithGainScaled(0.5 * direct.scale_limit)).stable);
    EXPECT_TRUE(verdict.stable);
  }
  // Laws that differ in ζ have no common h(jω): no cached route.
  laws = LoopSeedBank(250.0).laws();
  laws[2].zeta = 0.2;
  EXPECT_FALSE(measured.LoopEigenvalues(ControllerBank::PerCell(laws)));
  EXPECT_FALSE(LoopPlant(testing::SeedTwin().plant).LoopEigenvalues(LoopSeedBank(250.0)));
}

TEST(LoopPlantTest, AMeasuredPlantHasValuesOnItsOwnGridOnlyAndNoModel) {
  const LoopPlant measured = MeasuredSeed();
  EXPECT_EQ(measured.LoopResponse(MeasuredSeedLoop().grid()).num_frequencies(), 3000);
  ExpectLoopRefused(
      [&] { measured.LoopResponse(lti::FrequencyGrid::LogarithmicHz(1.0, 100.0, 10)); },
      {"seed.uff", "measured grid only", "3000 points"});
  ExpectLoopRefused([&] { measured.model(); },
                    {"seed.uff", "without a state-space model", "plant.model"});
  EXPECT_EQ(measured.QuasiStaticLoopGain(), testing::SeedTwin().plant.QuasiStaticLoopGain());
  EXPECT_EQ(DefaultSigns(measured), DefaultSigns(testing::SeedTwin().plant));
}

TEST(LoopPlantTest, MeasuredDataThatCannotBeALoopIsRefusedNamingTheSourceAndTheChannel) {
  const Eigen::MatrixXd qs = testing::SeedTwin().plant.QuasiStaticLoopGain();
  const lti::FrequencyGrid grid = lti::FrequencyGrid::LogarithmicHz(1.0, 100.0, 5);
  // Not square.
  ExpectLoopRefused(
      [&] { LoopPlant::Measured(lti::FrequencyResponse(grid, 7, 6), qs, {}, "rig.uff"); },
      {"rig.uff", "7 sensors × 6 actuators"});
  // A value that is not finite.
  lti::FrequencyResponse nan(grid, 2, 2, {"Va1", "Va2"}, {"Vs1", "Vs2"});
  nan(3, 1, 0) = {std::numeric_limits<double>::quiet_NaN(), 0.0};
  ExpectLoopRefused(
      [&] { LoopPlant::Measured(nan, Eigen::MatrixXd::Identity(2, 2), {}, "rig.uff"); },
      {"rig.uff", "Vs2/Va1", "not finite"});
  // G^qs of the wrong size.
  ExpectLoopRefused(
      [&] {
        LoopPlant::Measured(lti::FrequencyResponse(grid, 2, 2), Eigen::MatrixXd::Identity(3, 3), {},
                            "rig.uff");
      },
      {"rig.uff", "2×2", "3×3"});
}

}  // namespace
}  // namespace metabeam::control
