// End-to-end tests of the command-line tool's limits: the memory budget checked before the
// work, numeric options that refuse NaN and inf, and messages that name the option, key or
// file they are about.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "apps/cli_projects.h"

namespace {

namespace fs = std::filesystem;

// A refused estimate costs no work: the command must return well within this (the twin and the
// plant file load in a fraction of it).
constexpr double kRefusedWithinSeconds = 20.0;

// `text` with the first `from` replaced by `to` (std::regex trips GCC 12's
// -Wmaybe-uninitialized at -O1).
std::string ReplaceOnce(const std::string& text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  if (at == std::string::npos) {
    ADD_FAILURE() << "'" << from << "' not found";
    return text;
  }
  return text.substr(0, at) + to + text.substr(at + from.size());
}

using metabeam::testing::Result;
using metabeam::testing::Slurp;

class CliLimitsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("metabeam_limits_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const fs::path examples = fs::path(METABEAM_SOURCE_DIR) / "examples";
    for (const char* name : {"seed.toml", "ideal_plant_file.toml", "ideal_plant.json"})
      fs::copy_file(examples / name, dir_ / name);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Runs the tool with `args`, and `env` (e.g. "METABEAM_MAX_MEMORY=1G") in its environment.
  Result Run(const std::string& args, const std::string& env = "") const {
    const std::string cmd = (env.empty() ? "" : "env " + env + " ") + std::string(METABEAM_CLI) +
                            " " + args + " >" + (dir_ / "stdout").string() + " 2>" +
                            (dir_ / "stderr").string();
    const int status = std::system(cmd.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, Slurp(dir_ / "stdout"),
            Slurp(dir_ / "stderr")};
  }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  // A copy of the example `base` with the line that starts with `key =` replaced by `line`
  // (the line keeps its number), written as `name`; returns its path.
  std::string Variant(const std::string& base, const std::string& name, const std::string& key,
                      const std::string& line) const {
    std::istringstream in(Slurp(dir_ / base));
    std::string text, l;
    bool replaced = false;
    while (std::getline(in, l)) {
      if (!replaced && l.rfind(key + " =", 0) == 0) {
        l = line;
        replaced = true;
      }
      text += l + "\n";
    }
    EXPECT_TRUE(replaced) << key;
    std::ofstream(dir_ / name) << text;
    return Path(name);
  }

  // A copy of the example `base` with `text` appended, written as `name`; returns its path.
  std::string Appended(const std::string& base, const std::string& name,
                       const std::string& text) const {
    std::ofstream(dir_ / name) << Slurp(dir_ / base) << "\n" << text;
    return Path(name);
  }

  // The line number of the first line of `file` that starts with `prefix`.
  int LineOf(const std::string& file, const std::string& prefix) const {
    std::istringstream in(Slurp(file));
    int number = 0;
    for (std::string l; std::getline(in, l);) {
      ++number;
      if (l.rfind(prefix, 0) == 0) return number;
    }
    return 0;
  }

  // Runs `args`, expects exit code 2 with every needle in its one-line message; returns it.
  std::string ExpectBadInput(const std::string& args, const std::vector<std::string>& needles,
                             const std::string& env = "") const {
    const auto start = std::chrono::steady_clock::now();
    const Result r = Run(args, env);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_EQ(r.code, 2) << args << "\n" << r.err;
    for (const std::string& needle : needles)
      EXPECT_NE(r.err.find(needle), std::string::npos) << "missing '" << needle << "' in " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_LT(seconds, kRefusedWithinSeconds) << args;
    return r.err;
  }

  // The seed plant file with `edit` applied, written as `name`.
  template <class Edit>
  std::string PlantVariant(const std::string& name, Edit edit) const {
    nlohmann::json j = nlohmann::json::parse(Slurp(dir_ / "ideal_plant.json"));
    edit(j);
    std::ofstream(dir_ / name) << j.dump();
    return Path(name);
  }

  std::string StabilityArgs(const std::string& plant, const std::string& gain = "1",
                            const std::string& fc = "500") const {
    return "stability --plant " + plant + " --gain " + gain + " --zeta 0.1 --fc-hz " + fc;
  }

  fs::path dir_;
};

// ---- A: the memory budget --------------------------------------------------------------------

TEST_F(CliLimitsTest, DesignRefusesAnAnalysisGridBeyondTheBudgetNamingTheKeyAndItsLine) {
  const std::string project =
      Variant("ideal_plant_file.toml", "points.toml", "points", "points = 10000000");
  const int line = LineOf(project, "points =");
  ExpectBadInput("design " + project + " --fc-hz 500 --max-memory 1G",
                 {project + ":" + std::to_string(line) + ": analysis.points = 10000000",
                  "needs about", "16 B", "more than the budget of 1 GB", "--max-memory"});
}

TEST_F(CliLimitsTest, TheBudgetCanBeSetByTheEnvironmentAndTheOptionWins) {
  const std::string project =
      Variant("ideal_plant_file.toml", "points.toml", "points", "points = 2000000");
  ExpectBadInput("design " + project + " --fc-hz 500",
                 {"analysis.points = 2000000", "METABEAM_MAX_MEMORY=500M"},
                 "METABEAM_MAX_MEMORY=500M");
  // The option overrides the variable: with room for the work the estimate passes, and the
  // same refusal then names the option.
  ExpectBadInput("design " + project + " --fc-hz 500 --max-memory 400M", {"--max-memory 400M"},
                 "METABEAM_MAX_MEMORY=500G");
}

TEST_F(CliLimitsTest, AMalformedBudgetIsRefusedNamingItsSource) {
  ExpectBadInput("modes " + Path("ideal_plant_file.toml") + " --max-memory 8X",
                 {"--max-memory", "'8X'"});
  ExpectBadInput("modes " + Path("ideal_plant_file.toml"), {"METABEAM_MAX_MEMORY", "'lots'"},
                 "METABEAM_MAX_MEMORY=lots");
}

TEST_F(CliLimitsTest, ModelRefusesAResponseGridBeyondTheBudgetNamingTheOption) {
  ExpectBadInput("model " + Path("ideal_plant_file.toml") + " --out " + Path("r.csv") +
                     " --f-hz 1:2000:10000000 --max-memory 1G",
                 {"--f-hz 1:2000:10000000", "needs about", "1 GB"});
  EXPECT_FALSE(fs::exists(Path("r.csv")));
}

TEST_F(CliLimitsTest, SweepRefusesAGridOfPointsBeyondTheBudgetInsteadOfRunningOutOfMemory) {
  ExpectBadInput("sweep " + Path("ideal_plant_file.toml") +
                     " --gain 1:12:10000 --zeta 0.02:0.5:10000 --fc-hz 500 --max-memory 8G",
                 {"--gain 1:12:10000 × --zeta 0.02:0.5:10000", "100000000 points", "8 GB"});
}

TEST_F(CliLimitsTest, SimulateRefusesARecordBeyondTheBudgetFromTheOptionOrTheFile) {
  ExpectBadInput("simulate " + Path("ideal_plant_file.toml") + " --duration 100000 --max-memory 1G",
                 {"--duration 100000", "digital.fs_hz = 10000", "samples"});
  const std::string project =
      Appended("ideal_plant_file.toml", "long.toml", "[excitation]\nduration_s = 100000.0\n");
  ExpectBadInput("simulate " + project + " --max-memory 1G",
                 {project + ":" + std::to_string(LineOf(project, "duration_s =")) +
                  ": excitation.duration_s = 100000"});
}

TEST_F(CliLimitsTest, DesignRefusesTargetsBeyondTheBudgetNamingTheKey) {
  std::string list = "targets_hz = [";
  for (int k = 0; k < 200000; ++k) list += (k ? ", " : "") + std::to_string(100 + k % 400) + ".0";
  list += "]";
  const std::string project = Variant("seed.toml", "targets.toml", "targets_hz", list);
  ExpectBadInput("design " + project + " --max-memory 100M",
                 {"analysis.targets_hz = [200000 values]", "one design per target"});
}

TEST_F(CliLimitsTest, ABeamOfTenThousandCellsIsRefusedBeforeItsModesAreSolved) {
  std::string text = Slurp(dir_ / "seed.toml");
  text = ReplaceOnce(text, "\nlength_mm = 400.0", "\nlength_mm = 500100.0");
  text = ReplaceOnce(text, "\ncount = 7 ", "\ncount = 10000 ");
  text = ReplaceOnce(text, "\nmax_element_mm = 2.5", "\nmax_element_mm = 50.0");
  std::ofstream(dir_ / "long_beam.toml") << text;
  ExpectBadInput("modes " + Path("long_beam.toml") + " --max-memory 8G",
                 {"cells.count = 10000", "modes of", "DOFs", "more than the budget of 8 GB"});
}

TEST_F(CliLimitsTest, TheSeedProjectRunsWithinTheDefaultBudget) {
  const Result r = Run("modes " + Path("seed.toml"));
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("budget"), std::string::npos) << r.err;
}

// ---- B: NaN and inf on the command line ------------------------------------------------------

TEST_F(CliLimitsTest, EveryNumericOptionRefusesNanAndInfNamingTheOption) {
  const std::string seed = Path("ideal_plant_file.toml"), plant = Path("ideal_plant.json");
  ExpectBadInput("simulate " + seed + " --amplitude nan", {"--amplitude", "finite", "nan"});
  ExpectBadInput("simulate " + seed + " --duration nan", {"--duration", "finite"});
  ExpectBadInput("simulate " + seed + " --duration inf", {"--duration", "finite"});
  ExpectBadInput("design " + seed + " --fc-hz 500 --margin nan", {"--margin", "finite"});
  ExpectBadInput("design " + seed + " --fc-hz 500 --zeta-min nan", {"--zeta-min", "finite"});
  ExpectBadInput("design " + seed + " --fc-hz 500 --zeta-max -inf", {"--zeta-max", "finite"});
  ExpectBadInput("cells " + seed + " --fc-hz nan", {"--fc-hz", "finite"});
  ExpectBadInput(StabilityArgs(plant, "1", "nan"), {"--fc-hz", "finite"});
  ExpectBadInput(StabilityArgs(plant, "nan"), {"--gain", "finite"});
  ExpectBadInput("sweep " + seed + " --gain 1:nan:3 --zeta 0.1", {"--gain B", "finite"});
}

// ---- C: messages that name the option, key or file -------------------------------------------

TEST_F(CliLimitsTest, AnOverflowingGainIsTracedToTheOptions) {
  const std::string err = ExpectBadInput(StabilityArgs(Path("ideal_plant.json"), "1e308"),
                                         {"--gain 1e308", "cell 1", "lower the gain"});
  EXPECT_EQ(err.find("StateSpace()"), std::string::npos) << err;
  ExpectBadInput(StabilityArgs(Path("ideal_plant.json"), "1", "1e300"),
                 {"--fc-hz 1e300", "beyond the range"});
}

TEST_F(CliLimitsTest, ATinyFeedbackCapacitanceIsRefusedAtItsKey) {
  const std::string project = Variant("seed.toml", "cap.toml", "feedback_capacitance_nf",
                                      "feedback_capacitance_nf = 1e-300");
  ExpectBadInput("modes " + project,
                 {project + ":" + std::to_string(LineOf(project, "feedback_capacitance_nf =")) +
                      ": electrical.charge_amplifier.feedback_capacitance_nf",
                  "1e-300"});
}

TEST_F(CliLimitsTest, APlantEntryTooLargeToCloseTheLoopIsRefusedWithTheFileAndField) {
  const std::string plant =
      PlantVariant("huge_d.json", [](nlohmann::json& j) { j["D"][0][0] = 1e308; });
  ExpectBadInput(StabilityArgs(plant), {plant, "field 'D' entry (0, 0)", "1e+100"});
}

TEST_F(CliLimitsTest, AWrongLengthGainListIsPlacedAtItsKey) {
  const std::string project =
      Variant("ideal_plant_file.toml", "gains.toml", "gain_fraction", "gains = [1.0, 2.0]");
  ExpectBadInput("simulate " + project,
                 {project + ":" + std::to_string(LineOf(project, "gains =")) +
                  ": controller.gains must have one entry per cell (7); got 2."});
}

TEST_F(CliLimitsTest, AnAmplifierLimitIsReportedAtItsOwnKey) {
  const std::string project =
      Variant("seed.toml", "amp.toml", "output_max_v", "output_max_v = -5.0");
  ExpectBadInput("modes " + project,
                 {project + ":" + std::to_string(LineOf(project, "output_max_v =")) +
                  ": electrical.actuator_amplifier.output_max_v"});
}

TEST_F(CliLimitsTest, AnUnknownCommandIsNamed) {
  ExpectBadInput("frobnicate", {"unknown command 'frobnicate'", "design", "simulate"});
  ExpectBadInput("--max-memory 8G frobnicate", {"unknown command 'frobnicate'"});
}

TEST_F(CliLimitsTest, AFolderGivenAsTheProjectIsNamed) {
  ExpectBadInput("modes " + dir_.string(), {dir_.string(), "is a folder"});
}

TEST_F(CliLimitsTest, AnEmptyPlantFileNameIsRefusedAtItsKey) {
  const std::string project = Variant("ideal_plant_file.toml", "empty.toml", "file", "file = \"\"");
  ExpectBadInput("modes " + project, {project + ":" + std::to_string(LineOf(project, "file =")) +
                                      ": plant.file must name a plant JSON file"});
}

// ---- D: the smaller ones ---------------------------------------------------------------------

TEST_F(CliLimitsTest, ARatioOfZeroIsRefusedRatherThanTakenAsTheDefault) {
  ExpectBadInput("transmissibility --plant " + Path("ideal_plant.json") +
                     " --gain 1 --zeta 0.1 --fc-hz 500 --f-hz 1:2000:100 --ratio 0 --out " +
                     Path("t.csv"),
                 {"--ratio must be a cell in 1…7; got 0."});
}

TEST_F(CliLimitsTest, ASubnormalQuasiStaticGainIsRefusedWithTheFileAndField) {
  const std::string plant = PlantVariant("tiny_qs.json", [](nlohmann::json& j) {
    nlohmann::json qs = nlohmann::json::array();
    for (int i = 0; i < 7; ++i) {
      nlohmann::json row = nlohmann::json::array();
      for (int k = 0; k < 7; ++k) row.push_back(i == k ? 1e-320 : 0.0);
      qs.push_back(row);
    }
    j["quasi_static_gain"] = qs;
  });
  ExpectBadInput(StabilityArgs(plant),
                 {plant, "field 'quasi_static_gain' entry (0, 0)", "subnormal"});
}

TEST_F(CliLimitsTest, AnExperimentWithNoComparableBinSaysSoAndFails) {
  const std::string project =
      Appended("ideal_plant_file.toml", "loud.toml", "[excitation]\namplitude_v = 1e300\n");
  const Result r = Run("simulate " + project + " --duration 2");
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("no bin could be compared"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("RMS 0.000 dB over 0 of"), std::string::npos) << r.out;
}

TEST_F(CliLimitsTest, TheMainJobDoesNotQuoteAComparisonWithoutBins) {
  // One design target: the test is about the experiment's summary line.
  std::ofstream(Path("one.toml")) << metabeam::testing::WithTargets(
      Slurp(Path("ideal_plant_file.toml")), "500.0");
  const std::string project =
      Appended("one.toml", "loud.toml", "[excitation]\namplitude_v = 1e300\n");
  const Result r = Run("run " + project + " --out " + Path("out"));
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("experiment  no bin could be compared"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("RMS 0.000 dB"), std::string::npos) << r.out;
}

}  // namespace
