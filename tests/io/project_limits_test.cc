// The project file's limits: values that make no physical sense or would overflow, and the
// places (file:line) of keys for messages found after parsing.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "metabeam/io/project.h"
#include "testing/errors.h"

namespace metabeam::io {
namespace {

const std::string kPlantProject = "[plant]\nfile = \"p.json\"\n";
const std::string kBeamProject = "[beam]\nlength_mm = 400.0\n";

std::string LimitsErrorOf(const std::string& text) {
  return testing::InvalidArgumentMessage([&] { ParseProject(text, "dir/p.toml"); });
}

TEST(ProjectLimitsTest, EveryKeyGivenHasItsLineAndDefaultsHaveTheFile) {
  const Project p =
      ParseProject(kPlantProject + "\n[analysis]\npoints = 100\nf_stop_hz = 900.0\n", "dir/p.toml");
  EXPECT_EQ(p.key_lines.at("plant.file"), 2);
  EXPECT_EQ(p.key_lines.at("analysis.points"), 5);
  EXPECT_EQ(KeyPlace(p, "analysis.f_stop_hz"), "dir/p.toml:6");
  EXPECT_EQ(KeyPlace(p, "analysis.targets_hz"), "dir/p.toml");
}

TEST(ProjectLimitsTest, AnEmptyPlantFileNameIsRefusedAtItsLine) {
  EXPECT_EQ(LimitsErrorOf("[plant]\nfile = \"\"\n"),
            "dir/p.toml:2: plant.file must name a plant JSON file (metabeam.statespace/1); got "
            "\"\".");
}

TEST(ProjectLimitsTest, AFolderIsNotReadAsAnEmptyProject) {
  const std::string dir = std::filesystem::temp_directory_path().string();
  const std::string message = testing::InvalidArgumentMessage([&] { ReadProject(dir); });
  EXPECT_NE(message.find(dir + ": is a folder"), std::string::npos) << message;
}

TEST(ProjectLimitsTest, AQuantityThatIsSubnormalInSiUnitsIsRefusedAtItsKey) {
  const std::string message =
      LimitsErrorOf(kBeamProject + "[patch.ceramic]\nthickness_mm = 1e-307\n");
  EXPECT_NE(message.find("dir/p.toml:4: patch.ceramic.thickness_mm is too small"),
            std::string::npos)
      << message;
}

TEST(ProjectLimitsTest, ElectricalPartsOutsideTheirPhysicalRangeAreRefusedAtTheirKey) {
  EXPECT_EQ(LimitsErrorOf(kBeamProject +
                          "[electrical.charge_amplifier]\nfeedback_capacitance_nf = 1e-200\n"),
            "dir/p.toml:4: electrical.charge_amplifier.feedback_capacitance_nf must be in [1e-06, "
            "1e+09] (1 fF to 1 F); got 1e-200.");
  EXPECT_NE(
      LimitsErrorOf(kBeamProject + "[electrical.charge_amplifier]\nfeedback_resistance_mohm = "
                                   "1e200\n")
          .find("dir/p.toml:4: electrical.charge_amplifier.feedback_resistance_mohm must "
                "be in"),
      std::string::npos);
  // 0 means no cable.
  EXPECT_NO_THROW(ParseProject(
      kBeamProject + "[electrical.charge_amplifier]\ncable_capacitance_nf = 0.0\n", "p.toml"));
}

TEST(ProjectLimitsTest, AnAmplifierLimitIsReportedAtItsOwnKeyNotAtTheDigitalTable) {
  const std::string message =
      LimitsErrorOf(kBeamProject + "[electrical.actuator_amplifier]\noutput_max_v = -5.0\n");
  EXPECT_NE(message.find("dir/p.toml:4: electrical.actuator_amplifier.output_max_v"),
            std::string::npos)
      << message;
  EXPECT_EQ(message.find("digital.amplifier"), std::string::npos) << message;
}

}  // namespace
}  // namespace metabeam::io
