// End-to-end tests of `metabeam calibrate`: a calibrated project that every command reads, its
// JSON report, and the refusals of bad input with nothing written.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apps/cli_projects.h"

namespace {

namespace fs = std::filesystem;
using metabeam::testing::Result;
using metabeam::testing::Slurp;

const std::string kLoopChannels =
    " --sensors Vs1,Vs2,Vs3,Vs4,Vs5,Vs6,Vs7 --actuators Va1,Va2,Va3,Va4,Va5,Va6,Va7";

std::string CalibrationSource(const std::string& relative) {
  return std::string(METABEAM_SOURCE_DIR) + "/" + relative;
}

class CliCalibrateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("metabeam_cli_calibrate_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  Result Run(const std::string& args) const {
    const std::string cmd = std::string(METABEAM_CLI) + " " + args + " >" +
                            (dir_ / "stdout").string() + " 2>" + (dir_ / "stderr").string();
    const int status = std::system(cmd.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, Slurp(dir_ / "stdout"),
            Slurp(dir_ / "stderr")};
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  // The rig of examples/rig/rig_beam.toml measured on a short grid: every channel of its twin
  // (metabeam's FRF CSV), so that calibrate must be told the loop's channels.
  std::string Measure() const {
    const Result r = Run("model " + CalibrationSource("examples/rig/rig_beam.toml") +
                         " --f-hz 3:1800:300 --log --out " + Path("rig.csv"));
    EXPECT_EQ(r.code, 0) << r.err;
    return Path("rig.csv");
  }

  fs::path dir_;
};

TEST_F(CliCalibrateTest, TheSeedCalibratedToTheRigIsAProjectEveryCommandReads) {
  const std::string rig = Measure();
  const Result r = Run("calibrate " + CalibrationSource("examples/seed.toml") + " --measured " +
                       rig + kLoopChannels + " --out " + Path("cal.toml") + " --json " +
                       Path("cal.json") + " --date 2026-01-02 --report " + Path("report"));
  ASSERT_EQ(r.code, 0) << r.err;
  // The page and its JSON, with the figure index the browser check reads.
  EXPECT_TRUE(fs::exists(dir_ / "report" / "report.html"));
  const nlohmann::json page = nlohmann::json::parse(Slurp(dir_ / "report" / "calibration.json"));
  std::vector<std::string> keys;
  for (const auto& f : page["report"]["figures"]) keys.push_back(f["key"]);
  EXPECT_EQ(keys, (std::vector<std::string>{"collocated", "transfer", "modes", "mac", "residual",
                                            "parameters", "correlation"}));
  const std::string html = Slurp(dir_ / "report" / "report.html");
  EXPECT_NE(html.find("id=\"plot-mac\""), std::string::npos);
  const std::string text = Slurp(dir_ / "cal.toml");
  EXPECT_NE(text.find("calibrated against rig.csv on 2026-01-02"), std::string::npos);
  EXPECT_NE(text.find("youngs_modulus_gpa = "), std::string::npos);
  EXPECT_NE(text.find("# calibrated: "), std::string::npos);
  const nlohmann::json j = nlohmann::json::parse(Slurp(dir_ / "cal.json"));
  EXPECT_EQ(j["format"], "metabeam.calibration/1");
  EXPECT_TRUE(j["converged"].get<bool>());
  // The default set: E, the layout's offset, the damping of the modes in the band, the coupling.
  bool has_e = false, has_first = false;
  for (const auto& p : j["parameters"]) {
    if (p["key"] == "beam.youngs_modulus_gpa") has_e = true;
    if (p["key"] == "cells.first_center_mm") {
      has_first = true;
      EXPECT_NEAR(p["value"].get<double>(), 31.0, 0.01);  // the rig's cells are 1 mm further out
    }
  }
  EXPECT_TRUE(has_e && has_first);
  // The calibrated modes are the rig's (E stands for E and h together).
  for (const auto& m : j["modes"]["pairs"])
    EXPECT_LT(std::abs(m["error_percent"].get<double>()), 0.3) << m.dump();
  EXPECT_EQ(Run("modes " + Path("cal.toml")).code, 0);
  // The calibrated project names its source, and its report says so.
  EXPECT_NE(text.find("[calibration]"), std::string::npos);
  const Result run = Run("run " + Path("cal.toml") + " --out " + Path("run"));
  ASSERT_EQ(run.code, 0) << run.err;
  const nlohmann::json summary = nlohmann::json::parse(Slurp(dir_ / "run" / "summary.json"));
  EXPECT_EQ(fs::path(summary["calibration"]["measured"].get<std::string>()).filename(), "rig.csv")
      << summary["calibration"].dump();
  EXPECT_EQ(summary["calibration"]["date"], "2026-01-02");
  EXPECT_NE(Slurp(dir_ / "run" / "report.html").find("calibrated against"), std::string::npos);
}

TEST_F(CliCalibrateTest, AReportFolderThatIsNotAReportIsRefusedBeforeTheFit) {
  const std::string rig = Measure();
  fs::create_directories(dir_ / "notes");
  std::ofstream(dir_ / "notes" / "mine.txt") << "keep me\n";
  const Result r =
      Run("calibrate " + CalibrationSource("examples/seed.toml") + " --measured " + rig +
          kLoopChannels + " --out " + Path("cal.toml") + " --report " + Path("notes"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("notes"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("calibrating "), std::string::npos) << r.err;  // refused before the fit
  EXPECT_FALSE(fs::exists(Path("cal.toml")));
  EXPECT_EQ(Slurp(dir_ / "notes" / "mine.txt"), "keep me\n");

  // The project written into the report folder would be lost with it: refused up front.
  fs::create_directories(dir_ / "fresh");
  const Result inside =
      Run("calibrate " + CalibrationSource("examples/seed.toml") + " --measured " + rig +
          kLoopChannels + " --out " + Path("fresh/cal.toml") + " --report " + Path("fresh"));
  EXPECT_EQ(inside.code, 2) << inside.err;
  EXPECT_NE(inside.err.find("would be inside it"), std::string::npos) << inside.err;
  EXPECT_TRUE(fs::is_empty(dir_ / "fresh"));
}

TEST_F(CliCalibrateTest, BadInputIsOneLineAndWritesNothing) {
  const std::string rig = Measure();
  const std::string out = " --out " + Path("cal.toml") + " --json " + Path("cal.json");
  // The same data declared as a time response (metabeam's FRF CSV carries the function type).
  ASSERT_EQ(Run("convert " + rig + " " + Path("tagged.csv")).code, 0);
  std::string tagged = Slurp(dir_ / "tagged.csv");
  const size_t at = tagged.find("# function: frf\n");
  ASSERT_NE(at, std::string::npos);
  tagged.replace(at, std::string("# function: frf").size(), "# function: time_response");
  std::ofstream(dir_ / "time.csv") << tagged;
  struct Case {
    std::string args, message;
  };
  const Case cases[] = {
      {"calibrate " + CalibrationSource("examples/seed.toml") + " --measured " + rig +
           kLoopChannels + " --free beam.stiffness",
       "unknown parameter 'beam.stiffness'"},
      {"calibrate " + CalibrationSource("examples/seed.toml") + " --measured " + rig +
           kLoopChannels + " --free beam.thickness_mm --bound beam.thickness_mm=-1:3",
       "leaves the physical range"},
      {"calibrate " + CalibrationSource("examples/seed.toml") + " --measured " + rig +
           kLoopChannels + " --bound beam.thickness_mm=1:3",
       "the parameter is not free"},
      {"calibrate " + CalibrationSource("examples/seed.toml") + " --measured " + rig,
       "calibrate needs 7 sensors × 7 actuators"},
      {"calibrate " + CalibrationSource("examples/seed.toml") + " --measured " + rig +
           " --sensors Vs1,Vs2 --actuators Va1,Va2",
       "calibrate needs 7 sensors × 7 actuators"},
      {"calibrate " + CalibrationSource("examples/ideal_plant_file.toml") + " --measured " + rig +
           kLoopChannels,
       "calibrate needs a beam model"},
      {"calibrate " + CalibrationSource("examples/seed.toml") + " --measured " +
           Path("missing.uff") + kLoopChannels,
       "missing.uff"},
      {"calibrate " + CalibrationSource("examples/seed.toml") + " --measured " + Path("time.csv") +
           kLoopChannels,
       "calibrate needs an open-loop FRF matrix; the file holds time_response data"},
      {"calibrate " + CalibrationSource("examples/seed.toml") + " --measured " + rig +
           kLoopChannels + " --date 24.12.2026",
       "the date must be YYYY-MM-DD (a calendar day); got \"24.12.2026\""},
      {"calibrate " + CalibrationSource("examples/seed.toml") + " --measured " + rig +
           kLoopChannels + " --max-iterations 0",
       "--max-iterations must be in 1…10000; got 0"},
  };
  for (const Case& c : cases) {
    const Result r = Run(c.args + out);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_FALSE(fs::exists(Path("cal.toml"))) << c.args;
    EXPECT_FALSE(fs::exists(Path("cal.json"))) << c.args;
  }
}

}  // namespace
