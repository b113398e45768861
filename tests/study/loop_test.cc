#include "metabeam/study/loop.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

#include "metabeam/control/resonant_bank.h"
#include "metabeam/io/plant_json.h"
#include "metabeam/io/transmissibility_csv.h"
#include "testing/temp_dir.h"

namespace metabeam::study {
namespace {

lti::Plant SeedPlant() {
  return io::ReadPlantJson(METABEAM_SOURCE_DIR "/examples/ideal_plant.json");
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

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// The CSV written piece by piece is the whole grid's, byte for byte, however the grid is cut:
// in pieces of 1 (every frequency alone), 7 (the last piece shorter) and more than the grid.
TEST(LoopStudyTest, TheTransmissibilityWrittenPieceByPieceIsTheWholeGridsCsv) {
  const lti::Plant plant = SeedPlant();
  const control::ControllerBank bank = Bank(plant, 0.5);
  const lti::FrequencyGrid grid = lti::FrequencyGrid::LogarithmicHz(1, 2000, 50);
  for (const auto method :
       {analysis::ClosedLoopMethod::kFullSolve, analysis::ClosedLoopMethod::kBlockElimination}) {
    const TransmissibilityResult r = ComputeTransmissibility(plant, bank, grid, 1, method);
    ASSERT_EQ(r.status, TransmissibilityStatus::kComputed);
    const std::string whole = io::FormatTransmissibilityCsv(r.open_loop, r.closed_loop, 6);
    const testing::TempDir dir("metabeam_loop_study");
    for (const int piece : {1, 7, 50, 4096}) {
      std::string name = std::to_string(piece);  // (operator+ here trips GCC 12's -Wrestrict)
      name += ".csv";
      const std::string path = dir / name;
      WriteTransmissibilityCsv(plant, bank, grid, 1, 6, method, path, piece);
      EXPECT_TRUE(Slurp(path) == whole) << "piece " << piece;
    }
  }
}

TEST(LoopStudyTest, AStreamedTransmissibilityRefusesABadSensorOrPieceAndLeavesNoFile) {
  const lti::Plant plant = SeedPlant();
  const control::ControllerBank bank = Bank(plant, 0.5);
  const lti::FrequencyGrid grid = lti::FrequencyGrid::LogarithmicHz(1, 2000, 50);
  const testing::TempDir dir("metabeam_loop_study");
  const std::string path = dir / "t.csv";
  EXPECT_THROW(WriteTransmissibilityCsv(plant, bank, grid, 0, 7,
                                        analysis::ClosedLoopMethod::kFullSolve, path),
               std::invalid_argument);
  EXPECT_THROW(WriteTransmissibilityCsv(plant, bank, grid, 0, 6,
                                        analysis::ClosedLoopMethod::kFullSolve, path, 0),
               std::invalid_argument);
  EXPECT_EQ(dir.Entries(), 0);
}

}  // namespace
}  // namespace metabeam::study
