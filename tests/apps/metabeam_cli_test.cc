// End-to-end tests of the metabeam command-line tool: exit codes, messages and output files.

#include <gtest/gtest.h>
#include <metabeam/io/plant_json.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <complex>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "apps/cli_fixture.h"
#include "apps/cli_projects.h"

namespace {

namespace fs = std::filesystem;
using namespace metabeam;  // NOLINT(google-build-using-namespace): test file

// Full solve and block elimination agree to 1e-11 (closed_loop_test); the CSV keeps 17 digits.
constexpr double kMethodsAgree = 1e-11;
// 1/G^qs = 9.32788 is printed by make_ideal_plant.py to 6 digits.
constexpr double kPrintedDigits = 1e-4;
// gain_limit = gain_scale_limit × the given gain, both printed to 17 digits.
constexpr double kProductRoundOff = 1e-9;
// A plant identified from the twin's FRFs (order 30, reduced) reproduces the
// twin's bandgap to well within half a decibel.
constexpr double kIdentifiedAgreesDb = 0.5;

using metabeam::testing::Result;
using metabeam::testing::Slurp;

using metabeam::testing::CliTest;

TEST_F(CliTest, TransmissibilityWritesTheCsvAndPrintsTheVerdict) {
  const Result r =
      Run("transmissibility --plant " + Plant() +
          " --gain 4.66 --zeta 0.1 --fc-hz 500 --f-hz 1:2000:400 --log --out " + Path("t.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("verdict: stable"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("gain limit: "), std::string::npos) << r.out;
  const Csv csv = ReadCsv("t.csv");
  EXPECT_EQ(csv.header, "f_hz,ol_re,ol_im,cl_re,cl_im");
  EXPECT_EQ(csv.rows.size(), 400u);
}

TEST_F(CliTest, BlockAndFullMethodsWriteTheSameRatio) {
  for (const char* m : {"full", "block"}) {
    const Result r = Run("transmissibility --plant " + Plant() +
                         " --gain 3 --zeta 0.2 --fc-hz 250 --cell 2 "
                         "--ratio 5 --f-hz 100:400:31 --method " +
                         m + " --out " + Path(std::string(m) + ".csv"));
    ASSERT_EQ(r.code, 0) << r.err;
  }
  const Csv full = ReadCsv("full.csv"), block = ReadCsv("block.csv");
  ASSERT_EQ(full.rows.size(), 31u);
  ASSERT_EQ(block.rows.size(), 31u);
  for (size_t r = 0; r < full.rows.size(); ++r) {
    ASSERT_EQ(full.rows[r].size(), 5u);
    ASSERT_EQ(block.rows[r].size(), 5u);
    const double re = std::stod(full.rows[r][3]), im = std::stod(full.rows[r][4]);
    const double scale = kMethodsAgree * (std::abs(re) + std::abs(im));
    EXPECT_NEAR(std::stod(block.rows[r][3]), re, scale);
    EXPECT_NEAR(std::stod(block.rows[r][4]), im, scale);
  }
}

// x_k/x_1 = 1/D_k: the decomposition's D against the full solve of `transmissibility`, and
// D = α − c β with c the resonant law, on the seed plant file and on the seed project.
TEST_F(CliTest, StabilityJsonHasTheDocumentedKeys) {
  const Result r = Run("stability --plant " + Plant() +
                       " --gain 4.66 --zeta 0.1 --fc-hz 500 --json " + Path("s.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("closed-loop poles with the largest real parts"), std::string::npos);
  const auto j = nlohmann::json::parse(Slurp(Path("s.json")));
  for (const char* key : {"stable", "gain_limit", "gain_scale_limit", "qs_gain", "poles"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_TRUE(j["stable"].get<bool>());
  EXPECT_EQ(j["qs_gain"].size(), 7u);
  EXPECT_EQ(j["poles"].size(), 54u);  // 40 plant states + 2 per controller
  // The ideal plant's limit is its quasi-static limit 1/G^qs = 9.32788 (make_ideal_plant.py).
  EXPECT_NEAR(j["gain_limit"].get<double>(), 9.32788, kPrintedDigits);
  EXPECT_NEAR(j["gain_scale_limit"].get<double>() * 4.66, j["gain_limit"].get<double>(),
              kProductRoundOff);
}

TEST_F(CliTest, ZeroGainIsAnOpenLoopBaseline) {
  const Result r = Run("transmissibility --plant " + Plant() +
                       " --gain 0 --zeta 0.1 --fc-hz 500 --f-hz 1:2000:20 --out " + Path("t.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("not searched (every gain is 0)"), std::string::npos) << r.out;
  const Csv csv = ReadCsv("t.csv");
  ASSERT_EQ(csv.rows.size(), 20u);
  for (const auto& v : csv.rows) {
    ASSERT_EQ(v.size(), 5u);
    EXPECT_EQ(v[1], v[3]);  // closed loop = open loop, digit for digit
    EXPECT_EQ(v[2], v[4]);
  }
}

TEST_F(CliTest, BadInputExitsWithTwoAndOneLine) {
  const std::string common =
      " --gain 1 --zeta 0.1 --fc-hz 500 --f-hz 1:10:5 --out " + Path("t.csv");
  const std::string plant = "transmissibility --plant " + Plant();
  ExpectBadInput("transmissibility --plant /nonexistent.json" + common, "/nonexistent.json");

  std::ofstream(Path("bad.json")) << "{\"format\": \"metabeam.statespace/1\", \"A\": [[1e999]]}";
  ExpectBadInput("transmissibility --plant " + Path("bad.json") + common, "bad.json");

  std::ofstream(Path("short.json")) << R"({"format": "metabeam.statespace/1", "A": [[-1]],
      "B": [], "C": [[1]], "D": [[0]], "inputs": ["u"], "outputs": ["y"],
      "actuators": [0], "sensors": [0]})";
  ExpectBadInput("transmissibility --plant " + Path("short.json") + common,
                 "field 'B' must have 1 rows");

  ExpectBadInput(plant + " --gain nan --zeta 0.1 --fc-hz 500 --f-hz 1:10:5 --out x.csv", "--gain");
  ExpectBadInput(plant + " --gain 1,2, --zeta 0.1 --fc-hz 500 --f-hz 1:10:5 --out x.csv", "--gain");
  ExpectBadInput(plant + " --gain 1 --zeta 0.1 --fc-hz 500 --f-hz 10:1:5 --out x.csv", "--f-hz");
  ExpectBadInput(
      plant + " --gain 1 --zeta 0.1 --fc-hz 500 --f-hz 1:10:5 --out /nonexistent/dir/t.csv",
      "/nonexistent/dir/t.csv");
  ExpectBadInput("stability --plant " + Plant(), "--gain");  // --gain, --zeta, --fc-hz missing
}

TEST_F(CliTest, AnUnstableRequestExitsWithFourAndWritesNothing) {
  // An unstable loop is an answer, not bad input: it has no steady-state transmissibility.
  const Result r = Run("transmissibility --plant " + Plant() +
                       " --gain 20 --zeta 0.1 --fc-hz 500 --f-hz 1:2000:50 --out " + Path("t.csv"));
  EXPECT_EQ(r.code, 4);
  EXPECT_NE(r.err.find("unstable"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.out.find("verdict: unstable"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(Path("t.csv")));
  // Asking whether it is stable is not an error: the answer is "no".
  const Result s = Run("stability --plant " + Plant() + " --gain 20 --zeta 0.1 --fc-hz 500");
  EXPECT_EQ(s.code, 0) << s.err;
  EXPECT_NE(s.out.find("verdict: unstable"), std::string::npos);
}

TEST_F(CliTest, AComputationWithoutAResultExitsWithThree) {
  // Sensor 1 sees nothing, so x_1 = 0 and the ratios x_k/x_1 have no value.
  std::ofstream(Path("blind.json")) << R"({"format": "metabeam.statespace/1",
      "A": [[0, 1], [-10000, -2]], "B": [[0, 0], [1, 1]], "C": [[0, 0], [1, 0]],
      "D": [[0, 0], [0, 0]], "inputs": ["u1", "u2"], "outputs": ["y1", "y2"],
      "actuators": [0, 1], "sensors": [0, 1]})";
  const Result r =
      Run("transmissibility --plant " + Path("blind.json") +
          " --gain 0.1 --zeta 0.1 --sign -1 --fc-hz 5 --f-hz 1:10:5 --out " + Path("t.csv"));
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("x_1 is 0"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(Path("t.csv")));
}

TEST_F(CliTest, RunOnTheSeedProjectPrintsTheSummaryAndWritesResults) {
  const Result r =
      Run(std::string("run ") + METABEAM_SOURCE_DIR "/examples/seed.toml --out " + Path("out"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("verdict     stable"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("gain limit"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("x7/x1"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(Slurp(Path("out/summary.json")));
  EXPECT_TRUE(j["stable"].get<bool>());
  // At half the limit the seed design attenuates x7/x1 near f_c.
  EXPECT_LT(j["mean_db"].get<double>(), -3.0);
  EXPECT_TRUE(fs::exists(Path("out/transmissibility.csv")));
  // The report and the data behind it.
  for (const char* name : {"report.html", "data.mat", "plant.json", "controllers.json",
                           "controllers.h", "bandgaps.csv", "experiment.csv"})
    EXPECT_TRUE(fs::exists(Path("out/") + name)) << name;
  EXPECT_NE(r.out.find("report      " + Path("out") + "/report.html"), std::string::npos) << r.out;
  // One design per target of [analysis], high to low, and the experiment's comparison.
  ASSERT_EQ(j["targets"].size(), 4u);
  for (const auto& t : j["targets"]) EXPECT_TRUE(t["stable"].get<bool>()) << t;
  EXPECT_EQ(j["targets"][0]["fc_hz"], 500.0);
  EXPECT_LT(j["experiment"]["rms_db_error"].get<double>(), 0.5);
  EXPECT_NE(r.out.find("target      500 Hz"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("experiment  estimated vs digital prediction"), std::string::npos);
  // Beside it the shaker's: tip/base from the accelerometers, and a_tip/a_b at every target.
  EXPECT_LT(j["base_experiment"]["rms_db_error"].get<double>(), 0.5);
  EXPECT_NE(r.out.find("base        tip/base estimated vs digital prediction"), std::string::npos);
  ASSERT_EQ(j["tip"]["targets"].size(), 4u);
  EXPECT_LT(j["tip"]["targets"][0]["tip"]["depth_db"].get<double>(), -3.0);
  for (const char* name : {"tip.csv", "base_experiment.csv"})
    EXPECT_TRUE(fs::exists(Path("out/") + name)) << name;
  // Progress on stderr, one line per stage, counted: the report is the last.
  EXPECT_NE(r.err.find("[1/8] plant"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("[8/8] report …"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("[9/"), std::string::npos) << r.err;
  // The seed project builds the beam model: the charge amplifier's high-pass and the plant's
  // feedthrough put the true gain limit below the quasi-static one (1/0.5 = 2× the given gains).
  EXPECT_EQ(j["plant"], "beam model");
  EXPECT_EQ(j["frequencies_hz"].size(), 21u);
  EXPECT_GT(j["gain_scale_limit"].get<double>(), 1.0);
  EXPECT_LT(j["gain_scale_limit"].get<double>(), 2.0);
}

TEST_F(CliTest, RunAcceptsAPlantFileProjectAndWritesToOutByDefault) {
  // Without --out the report goes to out/<project name> under the working folder. (One design
  // target: the test is about where the report goes.)
  std::ofstream(Path("ideal_plant_file.toml")) << metabeam::testing::WithTargets(
      Slurp(METABEAM_SOURCE_DIR "/examples/ideal_plant_file.toml"), "500.0");
  fs::copy(METABEAM_SOURCE_DIR "/examples/ideal_plant.json", Path("ideal_plant.json"));
  const std::string cmd = "cd " + Path("") + " && " + METABEAM_CLI + " run " +
                          Path("ideal_plant_file.toml") + " >" + Path("o.txt") + " 2>" +
                          Path("e.txt");
  ASSERT_EQ(std::system(cmd.c_str()), 0) << Slurp(Path("e.txt"));
  EXPECT_NE(Slurp(Path("o.txt")).find("ideal_plant.json; 40 states"), std::string::npos)
      << Slurp(Path("o.txt"));
  EXPECT_TRUE(fs::exists(Path("out/ideal_plant_file/report.html")));
}

TEST_F(CliTest, AFailedRunLeavesTheEarlierReportAsItWas) {
  std::ofstream(Path("one.toml")) << metabeam::testing::WithTargets(
      Slurp(METABEAM_SOURCE_DIR "/examples/ideal_plant_file.toml"), "500.0");
  fs::copy(METABEAM_SOURCE_DIR "/examples/ideal_plant.json", Path("ideal_plant.json"));
  ASSERT_EQ(Run("run " + Path("one.toml") + " --out " + Path("out") + " --no-experiment").code, 0);
  fs::remove(Path("one.toml"));
  fs::remove(Path("ideal_plant.json"));
  const std::string before = Slurp(Path("out/summary.json"));
  // The same plant, excited at its last cell: refused after the plant is built.
  std::ofstream(Path("bad.toml")) << "[plant]\nfile = \"" METABEAM_SOURCE_DIR
                                     "/examples/ideal_plant.json\"\n[analysis]\nexcitation = 7\n";
  const Result bad = Run("run " + Path("bad.toml") + " --out " + Path("out"));
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("analysis.excitation must be a cell in 1…6"), std::string::npos)
      << bad.err;
  EXPECT_EQ(Slurp(Path("out/summary.json")), before);
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(Path(""))) ++entries;
  EXPECT_EQ(entries, 4);  // out, bad.toml, stdout, stderr: no temporary folder
}

TEST_F(CliTest, ModesPrintsTheTableAndWritesTheDocumentedJson) {
  const Result r = Run(std::string("modes ") + METABEAM_SOURCE_DIR "/examples/seed.toml --json " +
                       Path("modes.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("21 modes kept"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("cell 7"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("quasi-static loop gain"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(Slurp(Path("modes.json")));
  ASSERT_EQ(j["frequencies_hz"].size(), 21u);
  EXPECT_EQ(j["damping"].size(), 21u);
  ASSERT_EQ(j["qs_gain"].size(), 7u);
  EXPECT_EQ(j["qs_gain"][0].size(), 7u);
  ASSERT_EQ(j["slope_difference"].size(), 21u);
  EXPECT_EQ(j["slope_difference"][0].size(), 7u);
  // The first bending mode of the laminated seed beam, near the bare beam's 10.2 Hz.
  EXPECT_GT(j["frequencies_hz"][0].get<double>(), 9.0);
  EXPECT_LT(j["frequencies_hz"][0].get<double>(), 11.5);
  const double g11 = j["qs_gain"][0][0].get<double>(), g12 = j["qs_gain"][0][1].get<double>();
  EXPECT_GT(g11, 0.0);
  EXPECT_LT(std::abs(g12), 1e-9 * g11);
}

TEST_F(CliTest, ModelWritesAPlantThatRunAndStabilityAccept) {
  const std::string project = METABEAM_SOURCE_DIR "/examples/seed.toml";
  Result r = Run("model " + project + " --out " + Path("plant.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto plant = nlohmann::json::parse(Slurp(Path("plant.json")));
  EXPECT_EQ(plant["inputs"].back(), "a_base");
  EXPECT_EQ(plant["outputs"].back(), "a_tip");
  EXPECT_EQ(plant["quasi_static_gain"].size(), 7u);
  // The written plant keeps G^qs, so the sign rule works on it although its G(0) is 0.
  r = Run("stability --plant " + Path("plant.json") + " --gain 6 --zeta 0.1 --fc-hz 500");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("verdict: stable"), std::string::npos) << r.out;
}

TEST_F(CliTest, ModelWritesTheFrequencyResponseOfAllChannels) {
  const Result r = Run(std::string("model ") + METABEAM_SOURCE_DIR "/examples/seed.toml --f-hz " +
                       "1:2000:40 --log --out " + Path("frf.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  const Csv csv = ReadCsv("frf.csv");
  EXPECT_EQ(csv.header.substr(0, 32), "f_hz,re(Vs1/Va1),im(Vs1/Va1),re(");
  ASSERT_EQ(csv.rows.size(), 40u);
  EXPECT_EQ(csv.rows[0].size(), 1u + 2u * 9u * 8u);
}

TEST_F(CliTest, ModelErrorsNameTheProjectAndTheKey) {
  std::ofstream(Path("p.toml")) << "[beam]\n[modes]\ncount = 100000\n";
  const Result r = Run("modes " + Path("p.toml"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("p.toml: modes.count must be <= 348"), std::string::npos) << r.err;
}

TEST_F(CliTest, AMeshTooFineForTrustworthyModesIsRefusedNamingTheKey) {
  std::ofstream(Path("p.toml")) << "[beam]\n[mesh]\nmax_element_mm = 0.01\n";
  ExpectBadInput("modes " + Path("p.toml"), "p.toml: mesh.max_element_mm = 0.01 makes");
}

TEST_F(CliTest, DesignWritesTheDocumentedMetrics) {
  const Result r =
      Run(std::string("design ") + METABEAM_SOURCE_DIR +
          "/examples/seed.toml --fc-hz 500 --max-spillover-db none --json " + Path("d.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("6.0 dB band"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(Slurp(Path("d.json")));
  for (const char* key : {"stable", "gain", "zeta", "fc_hz", "sign", "gain_limit", "margin"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_TRUE(j["stable"].get<bool>());
  EXPECT_NEAR(j["gain_limit"].get<double>() / j["gain"].get<double>(), 2.0, kProductRoundOff);
  const auto& band = j["strain"]["bands"][1];
  for (const char* key :
       {"f_lo_hz", "f_hi_hz", "depth_db", "f_depth_hz", "mean_db", "rel_width", "spillover_db"})
    EXPECT_TRUE(band.contains(key)) << key;
  EXPECT_EQ(band["threshold_db"], 6.0);
  EXPECT_LT(band["f_lo_hz"].get<double>(), 500.0 * 1.3);
  EXPECT_TRUE(j.contains("tip"));
}

TEST_F(CliTest, DesignHonoursTheProjectsAnalysisBand) {
  // The objective's band comes from [analysis] band unless --band is given.
  std::string text = Slurp(METABEAM_SOURCE_DIR "/examples/ideal_plant_file.toml");
  const std::string key = "band = [0.9, 1.25]";
  ASSERT_NE(text.find(key), std::string::npos);
  text.replace(text.find(key), key.size(), "band = [0.95, 1.1]");
  std::ofstream(Path("p.toml")) << text;
  fs::copy_file(Plant(), Path("ideal_plant.json"));
  const Result r = Run("design " + Path("p.toml") + " --fc-hz 500 --json " + Path("d.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(Slurp(Path("d.json")));
  EXPECT_DOUBLE_EQ(j["band_hz"][0].get<double>(), 0.95 * 500.0);
  EXPECT_DOUBLE_EQ(j["band_hz"][1].get<double>(), 1.1 * 500.0);
  EXPECT_NE(r.out.find("over 475.0–550.0 Hz"), std::string::npos) << r.out;
  // --band still wins.
  const Result b =
      Run("design " + Path("p.toml") + " --fc-hz 500 --band 460:600 --json " + Path("b.json"));
  ASSERT_EQ(b.code, 0) << b.err;
  const auto jb = nlohmann::json::parse(Slurp(Path("b.json")));
  EXPECT_DOUBLE_EQ(jb["band_hz"][0].get<double>(), 460.0);
  EXPECT_DOUBLE_EQ(jb["band_hz"][1].get<double>(), 600.0);
}

TEST_F(CliTest, CellsAndDesignOnAnUnstableLoopExitWithFour) {
  // cells: the project's controllers far above their limit have no attenuation to lose.
  std::string text = Slurp(METABEAM_SOURCE_DIR "/examples/ideal_plant_file.toml");
  const std::string key = "gain_fraction = 0.5";
  ASSERT_NE(text.find(key), std::string::npos);
  text.replace(text.find(key), key.size(), "gain_fraction = 5.0");
  std::ofstream(Path("hot.toml")) << text;
  fs::copy_file(Plant(), Path("ideal_plant.json"));
  const Result cells = Run("cells " + Path("hot.toml") + " --fc-hz 500 --json " + Path("c.json"));
  EXPECT_EQ(cells.code, 4) << cells.err;
  EXPECT_NE(cells.err.find("unstable"), std::string::npos) << cells.err;
  EXPECT_FALSE(fs::exists(Path("c.json")));
  // design: an open loop with a pole at +1 rad/s has no stable design at any gain.
  std::ofstream(Path("u.json")) << R"({"format": "metabeam.statespace/1",
      "A": [[1, 0], [0, -1]], "B": [[1, 0], [0, 1]], "C": [[1, 0], [0, 1]],
      "D": [[0.1, 0], [0, 0.1]], "inputs": ["Va1", "Va2"], "outputs": ["Vs1", "Vs2"],
      "actuators": [0, 1], "sensors": [0, 1]})";
  std::ofstream(Path("u.toml")) << "[plant]\nfile = \"u.json\"\n[controller]\nfc_hz = 20.0\n"
                                   "sign = -1\n[analysis]\nf_start_hz = 1.0\nf_stop_hz = 100.0\n"
                                   "points = 200\ntargets_hz = [20.0]\n";
  const Result design = Run("design " + Path("u.toml") + " --json " + Path("d.json"));
  EXPECT_EQ(design.code, 4) << design.err;
  EXPECT_NE(design.err.find("open loop is unstable"), std::string::npos) << design.err;
  EXPECT_FALSE(fs::exists(Path("d.json")));
}

TEST_F(CliTest, SweepWritesOneRowPerPointAndReportsUnstablePoints) {
  const Result r = Run(std::string("sweep ") + METABEAM_SOURCE_DIR +
                       "/examples/seed.toml --gain 2,6,20 --zeta 0.1:0.2:2 --fc-hz 500 --out " +
                       Path("sw") + " --curves");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("6 points, 4 stable"), std::string::npos) << r.out;
  const Csv csv = ReadCsv("sw/sweep.csv");
  ASSERT_EQ(csv.rows.size(), 6u);
  EXPECT_EQ(csv.header.substr(0, 40), "gain,zeta,fc_hz,stable,gain_limit,margin");
  EXPECT_EQ(csv.rows[2][3], "0");  // g = 20 is past the limit
  EXPECT_EQ(csv.rows[1][3], "1");
  const auto j = nlohmann::json::parse(Slurp(Path("sw/sweep.json")));
  ASSERT_EQ(j["points"].size(), 6u);
  EXPECT_FALSE(j["points"][2]["stable"].get<bool>());
  EXPECT_GT(j["points"][2]["unstable_poles"].size(), 0u);
  EXPECT_FALSE(j["points"][2].contains("strain"));
  const Csv curves = ReadCsv("sw/curves.csv");
  EXPECT_EQ(std::count(curves.header.begin(), curves.header.end(), ','), 2 + 2 * 6);
  EXPECT_EQ(curves.header.substr(0, 26), "f_hz,ol_re,ol_im,p0_re,p0_");
}

TEST_F(CliTest, CellsShowsTheAttenuationLostPerCellBesideTheModalSlopes) {
  const Result r = Run(std::string("cells ") + METABEAM_SOURCE_DIR +
                       "/examples/seed.toml --fc-hz 500 --json " + Path("c.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(Slurp(Path("c.json")));
  ASSERT_EQ(j["cells"].size(), 7u);
  ASSERT_EQ(j["modes_near"].size(), 2u);
  EXPECT_EQ(j["modes_near"][0]["slope_difference"].size(), 7u);
  // At 500 Hz the last cell carries most of the band.
  double most = -1e9;
  int which = 0;
  for (const auto& c : j["cells"]) {
    if (c["lost_db"].get<double>() > most) {
      most = c["lost_db"].get<double>();
      which = c["cell"].get<int>();
    }
  }
  EXPECT_EQ(which, 7);
}

TEST_F(CliTest, ModesAndModelReadAPlantFile) {
  const std::string project = METABEAM_SOURCE_DIR "/examples/ideal_plant_file.toml";
  const Result m = Run("modes " + project + " --json " + Path("modes.json"));
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_NE(m.out.find("poles of the plant as modes"), std::string::npos) << m.out;
  EXPECT_NE(m.out.find("quasi-static loop gain"), std::string::npos) << m.out;
  const auto j = nlohmann::json::parse(Slurp(Path("modes.json")));
  const lti::Plant plant = io::ReadPlantJson(METABEAM_SOURCE_DIR "/examples/ideal_plant.json");
  // One entry per pole pair or real pole, ascending, and the plant's own G^qs.
  const auto f = j["frequencies_hz"].get<std::vector<double>>();
  ASSERT_FALSE(f.empty());
  EXPECT_TRUE(std::is_sorted(f.begin(), f.end()));
  const Eigen::MatrixXd qs = plant.QuasiStaticLoopGain();
  ASSERT_EQ(j["qs_gain"].size(), static_cast<std::size_t>(qs.rows()));
  for (Eigen::Index i = 0; i < qs.rows(); ++i)
    EXPECT_DOUBLE_EQ(j["qs_gain"][i][i].get<double>(), qs(i, i));
  int pairs = 0;
  for (const auto& p : plant.state_space().Poles()) pairs += p.imag() > 0.0 ? 1 : 0;
  int listed_pairs = 0;
  for (const auto& k : j["kind"]) listed_pairs += k == "pair" ? 1 : 0;
  EXPECT_EQ(listed_pairs, pairs);

  // model writes the plant file back, and its response.
  ASSERT_EQ(Run("model " + project + " --out " + Path("p.json")).code, 0);
  const lti::Plant back = io::ReadPlantJson(Path("p.json"));
  EXPECT_EQ(back.state_space().A(), plant.state_space().A());
  const Result r = Run("model " + project + " --f-hz 10:1000:5 --out " + Path("g.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("at 5 frequencies"), std::string::npos) << r.out;
}

TEST_F(CliTest, SimulateRunsTheExperimentAndWritesTheDocumentedJson) {
  const Result r =
      Run(std::string("simulate ") + METABEAM_SOURCE_DIR "/examples/seed.toml --json " +
          Path("sim.json") + " --out " + Path("sim") + " --time-series --duration 4");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("estimated vs digital prediction"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("saturation  0"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("simulating 4 s"), std::string::npos) << r.err;
  const auto j = nlohmann::json::parse(Slurp(Path("sim.json")));
  for (const char* key :
       {"rms_db_error", "max_db_error", "coherence_threshold", "coherent_fraction",
        "digital_vs_continuous_db", "saturation_count", "real_time_factor"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_LT(j["rms_db_error"].get<double>(), 0.5);
  EXPECT_GT(j["coherent_fraction"].get<double>(), 0.3);
  EXPECT_EQ(j["saturation_count"].get<int>(), 0);
  EXPECT_EQ(j["samples"].get<int>(), 40000);
  const Csv est = ReadCsv("sim/estimated.csv"), pred = ReadCsv("sim/predicted.csv");
  EXPECT_EQ(est.header.rfind("f_hz,re_1,im_1,coherence_1", 0), 0u) << est.header;
  EXPECT_EQ(est.rows.size(), pred.rows.size());
  EXPECT_EQ(est.rows[0].size(), 1u + 3 * 7);
  EXPECT_EQ(pred.rows[0].size(), 1u + 4 * 7);
  const Csv ts = ReadCsv("sim/time_series.csv");
  EXPECT_EQ(ts.rows.size(), 40000u);
  EXPECT_EQ(ts.rows[0].size(), 2u + 7 + 7);
}

TEST_F(CliTest, SimulateCountsSaturationOfALargeExcitation) {
  const Result r =
      Run(std::string("simulate ") + METABEAM_SOURCE_DIR "/examples/seed.toml --json " +
          Path("sim.json") + " --duration 2 --amplitude 4");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(Slurp(Path("sim.json")));
  EXPECT_GT(j["saturation"]["amplifier"].get<int>(), 0);
  EXPECT_GE(j["saturation_count"].get<int>(), j["saturation"]["amplifier"].get<int>());
  EXPECT_NE(r.err.find("samples clipped"), std::string::npos) << r.err;
}

TEST_F(CliTest, ExportWritesTheBankAsJsonAndAsACHeader) {
  const std::string project = METABEAM_SOURCE_DIR "/examples/seed.toml";
  ASSERT_EQ(Run("export " + project + " --format json --out " + Path("bank.json")).code, 0);
  const auto j = nlohmann::json::parse(Slurp(Path("bank.json")));
  EXPECT_EQ(j["fs_hz"].get<double>(), 10000.0);
  ASSERT_EQ(j["cells"].size(), 7u);
  for (const char* c : {"b0", "b1", "b2", "a1", "a2"}) {
    EXPECT_TRUE(j["cells"][0]["double"].contains(c)) << c;
    EXPECT_TRUE(j["cells"][0]["fixed"][c].is_number_integer()) << c;
  }
  ASSERT_EQ(Run("export " + project + " --format c-header --out " + Path("bank.h")).code, 0);
  EXPECT_NE(Slurp(Path("bank.h")).find("#define METABEAM_BANK_CELLS 7"), std::string::npos);
  ExpectBadInput("export " + project + " --format yaml --out " + Path("x"), "--format");
  EXPECT_FALSE(fs::exists(Path("x")));
}

TEST_F(CliTest, SimulateRefusesAnUnstableDigitalLoopAndWritesNothing) {
  std::ofstream(Path("p.toml")) << Slurp(METABEAM_SOURCE_DIR "/examples/seed.toml") << "\n";
  // Five samples of delay: the seed design is then unstable (the limit falls to ≈ 0.13×).
  std::string text = Slurp(Path("p.toml"));
  const std::string key = "delay_samples = 1 ";
  text.replace(text.find(key), key.size(), "delay_samples = 5 ");
  std::ofstream(Path("p.toml")) << text;
  const Result r = Run("simulate " + Path("p.toml") + " --json " + Path("sim.json"));
  EXPECT_EQ(r.code, 4);
  EXPECT_NE(r.err.find("the digital loop is unstable"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(Path("sim.json")));
}

TEST_F(CliTest, SimulateRejectsBadOptionsNamingThem) {
  const std::string project = METABEAM_SOURCE_DIR "/examples/seed.toml";
  ExpectBadInput("simulate " + project + " --excitation sweep", "log_chirp");
  ExpectBadInput("simulate " + project + " --duration -1", "--duration");
  ExpectBadInput("simulate " + project + " --duration 0", "--duration");
  ExpectBadInput("simulate " + project + " --amplitude 0", "--amplitude");
  ExpectBadInput("simulate " + project + " --duration 0.2", "segment");
  ExpectBadInput("simulate " + project + " --time-series", "--out");
}

TEST_F(CliTest, ConvertMovesAMeasurementBetweenFormatsAndDescribesIt) {
  const std::string uff = METABEAM_SOURCE_DIR "/tests/data/uff/sample_dataset58_psd.uff";
  const Result info = Run("convert " + uff + " --info");
  ASSERT_EQ(info.code, 0) << info.err;
  EXPECT_NE(info.out.find("3201 points"), std::string::npos) << info.out;
  ASSERT_EQ(Run("convert " + uff + " " + Path("psd.mat")).code, 0);
  ASSERT_EQ(Run("convert " + Path("psd.mat") + " " + Path("psd.csv")).code, 0);
  ASSERT_EQ(Run("convert " + Path("psd.csv") + " " + Path("psd.uff")).code, 0);
  const Result back = Run("convert " + Path("psd.uff") + " --info");
  ASSERT_EQ(back.code, 0) << back.err;
  EXPECT_NE(back.out.find("3201 points"), std::string::npos) << back.out;
  EXPECT_NE(back.out.find("power spectral density"), std::string::npos) << back.out;
  ExpectBadInput("convert " + uff + " " + Path("x.xlsx"), ".xlsx");
  EXPECT_FALSE(fs::exists(Path("x.xlsx")));
}

TEST_F(CliTest, IdentifyWritesThePlantAndTheDocumentedReport) {
  // The seed twin's response of every channel, as `model` writes it, fitted with 30 poles.
  const Result r = Run(std::string("model ") + METABEAM_SOURCE_DIR "/examples/seed.toml" +
                       " --f-hz 5:2000:600 --log --out " + Path("frf.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  const Result fit =
      Run("identify " + Path("frf.csv") + " --order 30 --weight inverse_magnitude --out " +
          Path("id.json") + " --json " + Path("fit.json"));
  ASSERT_EQ(fit.code, 0) << fit.err;
  const auto j = nlohmann::json::parse(Slurp(Path("fit.json")));
  for (const char* key : {"poles", "rms_rel_error", "order", "iterations", "converged",
                          "weighted_rel_error", "noise_level", "order_stop"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["order"].get<int>(), 30);
  EXPECT_EQ(j["order_stop"].get<std::string>(), "fixed");
  EXPECT_TRUE(j["tried_orders"].empty());
  EXPECT_LT(j["worst_rms_rel_error"].get<double>(), 1e-3);
  EXPECT_TRUE(fs::exists(Path("id.json")));
  ExpectBadInput("identify " + Path("frf.csv") + " --order -3 --out " + Path("x.json"), "--order");
  ExpectBadInput("identify " + Path("frf.csv") + " --outputs Vs9 --out " + Path("x.json"),
                 "no output named 'Vs9'");
}

TEST_F(CliTest, IdentifyPrintsEveryOrderTheAutomaticSearchTried) {
  // Two cells of the seed twin on a coarse grid: a search of a fraction of a second (the
  // search itself is tested on a measurement in tests/sysid/auto_order_test.cc).
  const Result model = Run(std::string("model ") + METABEAM_SOURCE_DIR "/examples/seed.toml" +
                           " --f-hz 5:2000:300 --log --out " + Path("frf.csv"));
  ASSERT_EQ(model.code, 0) << model.err;
  const Result fit = Run("identify " + Path("frf.csv") +
                         " --outputs Vs1,Vs2 --inputs Va1,Va2 --order auto --out " +
                         Path("id.json") + " --json " + Path("fit.json"));
  ASSERT_EQ(fit.code, 0) << fit.err;
  const auto j = nlohmann::json::parse(Slurp(Path("fit.json")));
  const auto orders = j["tried_orders"].get<std::vector<int>>();
  const auto worst = j["tried_errors"].get<std::vector<double>>();
  const auto weighted = j["tried_weighted_errors"].get<std::vector<double>>();
  ASSERT_FALSE(orders.empty());
  EXPECT_EQ(worst.size(), orders.size());
  EXPECT_EQ(weighted.size(), orders.size());
  EXPECT_GT(j["noise_level"].get<double>(), 0.0);
  const std::string stop = j["order_stop"].get<std::string>();
  EXPECT_NE(fit.out.find("orders tried (" + stop + "):"), std::string::npos) << fit.out;
  EXPECT_NE(fit.out.find("noise       "), std::string::npos) << fit.out;
  // One line per order tried, in the order tried, the chosen one marked.
  size_t at = fit.out.find("orders tried");
  for (int order : orders) {
    const std::string number = std::to_string(order);
    const std::string row = "\n" + std::string(6 - number.size(), ' ') + number + " ";
    at = fit.out.find(row, at);
    ASSERT_NE(at, std::string::npos) << "no line for order " << order << " in\n" << fit.out;
  }
  const std::string chosen = std::to_string(j["order"].get<int>());
  const size_t mark = fit.out.find("  chosen\n");
  ASSERT_NE(mark, std::string::npos) << fit.out;
  const size_t line = fit.out.rfind('\n', mark);
  EXPECT_EQ(fit.out.substr(line + 1, 6), std::string(6 - chosen.size(), ' ') + chosen) << fit.out;
}

// Measured 7×7 loop FRFs (the twin's, as a lab would record them) → identify → id.json and
// fit.json, and a project p.toml that names the identified plant with one design target (the
// identified plant has no modal form, so each design's gain limits take dense eigenvalue
// solves). Each of the three tests below starts from it; they are apart so that ctest runs them
// side by side. --reduce: residue components that change no entry measurably are dropped, so
// the plant keeps fewer than the column realization's 22 · 7 states. (22 poles are enough for
// the band to agree within kIdentifiedAgreesDb, 0.03 dB in mean and 0.16 dB in depth in release;
// the dense eigenvalue solves of the study cost about 3/4 of what they cost on 26 poles.)
class CliIdentifiedTest : public CliTest {
 protected:
  Result IdentifySeedLoop() const {
    const Result model = Run(std::string("model ") + METABEAM_SOURCE_DIR "/examples/seed.toml" +
                             " --f-hz 1:2000:2000 --log --out " + Path("frf.csv"));
    if (model.code != 0) return model;
    std::ofstream(Path("p.toml"))
        << "[plant]\nfile = \"id.json\"\n[analysis]\ntargets_hz = [500.0]\n";
    return Run("identify " + Path("frf.csv") +
               " --outputs Vs1,Vs2,Vs3,Vs4,Vs5,Vs6,Vs7 --inputs Va1,Va2,Va3,Va4,Va5,Va6,Va7"
               " --order 22 --weight inverse_magnitude --symmetric --reduce --out " +
               Path("id.json") + " --json " + Path("fit.json"));
  }
};

TEST_F(CliIdentifiedTest, AnIdentifiedPlantRunsThroughTheMainJob) {
  // identify → run: the same verdict and nearly the same bandgap as the twin.
  const Result fit = IdentifySeedLoop();
  ASSERT_EQ(fit.code, 0) << fit.err;
  EXPECT_NE(fit.out.find("G^qs declared"), std::string::npos) << fit.out;
  const auto report = nlohmann::json::parse(Slurp(Path("fit.json")));
  EXPECT_LT(report["realized_states"].get<int>(), 22 * 7);
  EXPECT_EQ(io::ReadPlantJson(Path("id.json")).state_space().num_states(),
            report["realized_states"].get<int>());
  // Without the experiment, which AnIdentifiedPlantRunsTheSampledDataExperiment runs: on a
  // dense plant of about 150 states it is the longest stage.
  const Result r = Run("run " + Path("p.toml") + " --no-experiment --out " + Path("out"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("verdict     stable"), std::string::npos) << r.out;
  const auto identified = nlohmann::json::parse(Slurp(Path("out/summary.json")));
  // The twin at the same single target.
  std::ofstream(Path("twin.toml"))
      << metabeam::testing::WithTargets(Slurp(METABEAM_SOURCE_DIR "/examples/seed.toml"), "500.0");
  const Result t = Run("run " + Path("twin.toml") + " --no-experiment --out " + Path("twin"));
  ASSERT_EQ(t.code, 0) << t.err;
  const auto twin = nlohmann::json::parse(Slurp(Path("twin/summary.json")));
  // The quasi-static gain is read from the fitted plateau (a few per cent off), and the gains
  // follow it: the mean attenuation agrees to a fraction of a dB.
  EXPECT_NEAR(identified["mean_db"].get<double>(), twin["mean_db"].get<double>(),
              kIdentifiedAgreesDb);
  EXPECT_NEAR(identified["depth_db"].get<double>(), twin["depth_db"].get<double>(),
              kIdentifiedAgreesDb);
}

TEST_F(CliIdentifiedTest, EveryCommandTakesAnIdentifiedPlant) {
  const Result fit = IdentifySeedLoop();
  ASSERT_EQ(fit.code, 0) << fit.err;
  const std::string p = Path("p.toml");
  const std::string loop_controller = " --gain 6.8 --zeta 0.1 --fc-hz 500";
  for (const std::string& args :
       {"modes " + p, "model " + p + " --out " + Path("again.json"),
        "design " + p + " --zeta-min 0.1 --zeta-max 0.1", "sweep " + p + " --gain 2,6.8 --zeta 0.1",
        "cells " + p + " --fc-hz 500", "export " + p + " --format c-header --out " + Path("c.h"),
        "stability --plant " + Path("id.json") + loop_controller,
        "transmissibility --plant " + Path("id.json") + loop_controller +
            " --f-hz 100:1000:50 --out " + Path("t.csv")}) {
    const Result c = Run(args);
    EXPECT_EQ(c.code, 0) << args << "\n" << c.err;
  }
}

TEST_F(CliIdentifiedTest, AnIdentifiedPlantRunsTheSampledDataExperiment) {
  const Result fit = IdentifySeedLoop();
  ASSERT_EQ(fit.code, 0) << fit.err;
  // One Welch segment (8192 samples at 10 kHz) and a little more.
  const Result c = Run("simulate " + Path("p.toml") + " --duration 1");
  EXPECT_EQ(c.code, 0) << c.err;
  EXPECT_NE(c.out.find("depth"), std::string::npos) << c.out;
}

}  // namespace
