#include "metabeam/study/budget.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "metabeam/io/project.h"
#include "metabeam/study/project_plant.h"
#include "testing/errors.h"

namespace metabeam::study {
namespace {

const std::string kSeed = METABEAM_SOURCE_DIR "/examples/seed.toml";
const std::string kSeedPlantFile = METABEAM_SOURCE_DIR "/examples/ideal_plant_file.toml";

// Sizes parse by decimal multiples; their doubles are exact for these values.
constexpr double kExact = 0.0;

TEST(BudgetTest, ByteSizesReadDecimalMultiplesWithAnOptionalB) {
  EXPECT_NEAR(ParseByteSize("8G", "--max-memory"), 8e9, kExact);
  EXPECT_NEAR(ParseByteSize("500M", "--max-memory"), 500e6, kExact);
  EXPECT_NEAR(ParseByteSize("1.5G", "--max-memory"), 1.5e9, kExact);
  EXPECT_NEAR(ParseByteSize("64KB", "--max-memory"), 64e3, kExact);
  EXPECT_NEAR(ParseByteSize("2t", "--max-memory"), 2e12, kExact);
  EXPECT_NEAR(ParseByteSize("1000", "--max-memory"), 1000.0, kExact);
}

TEST(BudgetTest, MalformedOrNonPositiveSizesAreRefusedNamingTheOption) {
  for (const char* text : {"", "G", "8X", "-1G", "0", "nanG", "inf", "1e400G", "8 G"}) {
    const std::string message =
        testing::InvalidArgumentMessage([&] { ParseByteSize(text, "--max-memory"); });
    EXPECT_NE(message.find("--max-memory must be a size"), std::string::npos) << text;
  }
}

TEST(BudgetTest, TheDefaultBudgetIsHalfThePhysicalMemory) {
  const double physical = PhysicalMemoryBytes();
  ASSERT_GT(physical, 0.0);  // Linux reports it
  EXPECT_EQ(DefaultResourceBudget().bytes, kDefaultMemoryFraction * physical);
  EXPECT_NE(DefaultResourceBudget().source.find("half of the"), std::string::npos);
}

TEST(BudgetTest, TheSizesOfABeamModelAreThoseOfItsTwin) {
  const io::Project project = io::ReadProject(kSeed);
  const ModelSize size = SizeOfProjectPlant(project);
  const beam::Twin twin = BuildProjectTwin(project, *project.beam);
  EXPECT_EQ(size.cells, 7);
  EXPECT_EQ(size.dofs, twin.num_dofs);
  EXPECT_EQ(size.modes, twin.mechanical.num_modes());
  EXPECT_EQ(size.states, twin.plant.state_space().num_states());
  EXPECT_EQ(size.inputs, twin.plant.state_space().num_inputs());
  EXPECT_EQ(size.outputs, twin.plant.state_space().num_outputs());
}

TEST(BudgetTest, TheDesignEstimateHoldsAtLeastTheLoopResponseCubeAndGrowsWithThePoints) {
  io::Project project = io::ReadProject(kSeedPlantFile);
  const ModelSize size = SizeOfProjectPlant(project);
  EXPECT_EQ(size.states, 40);
  project.analysis.points = 1'000'000;
  const ResourceEstimate a = EstimateDesign(project, size, 1.0, "--fc-hz");
  // DesignEvaluator keeps G(jω) (n × n complex) at every frequency, and the engine a copy.
  const double cube = 1e6 * 7.0 * 7.0 * 16.0;
  EXPECT_GT(a.bytes(), 2.0 * cube);
  EXPECT_NE(a.Largest().driver.find("analysis.points = 1000000"), std::string::npos);
  project.analysis.points = 2'000'000;
  const ResourceEstimate b = EstimateDesign(project, size, 1.0, "--fc-hz");
  EXPECT_GT(b.bytes(), 1.9 * a.bytes());
}

TEST(BudgetTest, CheckBudgetNamesTheDriverTheEstimateAndTheBudget) {
  io::Project project = io::ReadProject(kSeedPlantFile);
  project.analysis.points = 10'000'000;
  const ResourceEstimate e = EstimateDesign(project, SizeOfProjectPlant(project), 1.0, "--fc-hz");
  const std::string message = testing::InvalidArgumentMessage([&] {
    CheckBudget(e, {1e9, "--max-memory 1G"});
  });
  EXPECT_NE(message.find(kSeedPlantFile + ":23: analysis.points = 10000000 needs about"),
            std::string::npos)
      << message;
  EXPECT_NE(message.find("more than the budget of 1 GB (--max-memory 1G)"), std::string::npos)
      << message;
  EXPECT_NO_THROW(CheckBudget(e, {2.0 * e.bytes(), "test"}));
}

TEST(BudgetTest, ALargeLoopGetsATimeNoteAndTheSeedDoesNot) {
  ModelSize big;
  big.cells = 7;
  big.inputs = 8;
  big.outputs = 9;
  big.states = 5000;
  big.driver = "plant file 'big.json' (5000 states, 7 cells)";
  const auto note = TimeNote(EstimateLoop(big));
  ASSERT_TRUE(note.has_value());
  EXPECT_NE(note->find("big.json"), std::string::npos) << *note;
  EXPECT_NE(note->find("eigenvalue problems"), std::string::npos) << *note;
  const io::Project seed = io::ReadProject(kSeedPlantFile);
  EXPECT_FALSE(TimeNote(EstimateLoop(SizeOfProjectPlant(seed))).has_value());
}

TEST(BudgetTest, AProjectDriverPlacesTheKeyAtItsLineOrTheFile) {
  const io::Project project = io::ReadProject(kSeed);
  EXPECT_EQ(ProjectDriver(project, "analysis.points", "4000"),
            kSeed + ":" + std::to_string(project.key_lines.at("analysis.points")) +
                ": analysis.points = 4000");
  EXPECT_EQ(ProjectDriver(project, "estimation.not_given", "1"),
            kSeed + ": estimation.not_given = 1");
}

}  // namespace
}  // namespace metabeam::study
