#include "metabeam/study/loop.h"

#include <gtest/gtest.h>

#include <cmath>

#include "metabeam/control/resonant_bank.h"
#include "metabeam/io/plant_json.h"

namespace metabeam::study {
namespace {

lti::Plant SeedPlant() {
  return io::ReadPlantJson(METABEAM_SOURCE_DIR "/examples/seed_plant.json");
}

control::ControllerBank Bank(const lti::Plant& plant, double gain_fraction) {
  control::ResonantBankSpec spec;
  spec.gain_fraction = gain_fraction;
  return control::MakeResonantBank(plant, spec);
}

TEST(LoopStudyTest, AnUnstableLoopHasNoTransmissibility) {
  const lti::Plant plant = SeedPlant();
  const TransmissibilityResult r = ComputeTransmissibility(
      plant, Bank(plant, 3.0), lti::FrequencyGrid::LogarithmicHz(1, 2000, 50), 0,
      analysis::ClosedLoopMethod::kFullSolve);
  EXPECT_EQ(r.status, TransmissibilityStatus::kUnstable);
  EXPECT_FALSE(r.loop.stability.stable);
  EXPECT_EQ(r.closed_loop.response.size(), 0);
}

TEST(LoopStudyTest, AStableLoopHasTheClosedLoopOfTheAnalysisModule) {
  const lti::Plant plant = SeedPlant();
  const control::ControllerBank bank = Bank(plant, 0.5);
  const lti::FrequencyGrid grid = lti::FrequencyGrid::LogarithmicHz(1, 2000, 50);
  const TransmissibilityResult r =
      ComputeTransmissibility(plant, bank, grid, 0, analysis::ClosedLoopMethod::kBlockElimination);
  ASSERT_EQ(r.status, TransmissibilityStatus::kComputed);
  const analysis::Transmissibility direct = analysis::ClosedLoopTransmissibility(
      plant.LoopResponse(grid), bank, 0, analysis::ClosedLoopMethod::kBlockElimination);
  EXPECT_EQ(r.closed_loop.ratio, direct.ratio);  // the same computation, the same bits
  const nlohmann::json j = StabilityJson(r.loop);
  EXPECT_TRUE(j["stable"].get<bool>());
  EXPECT_EQ(j["gain_limit_status"], "found");
  EXPECT_EQ(j["poles"].size(), static_cast<size_t>(r.loop.stability.poles.size()));
}

}  // namespace
}  // namespace metabeam::study
