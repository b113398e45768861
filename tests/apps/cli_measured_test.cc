// End-to-end tests of measured FRFs as a plant: `stability --frf`, `transmissibility --frf`,
// `run` on a project with [plant] frf and [measured] closed_loop, and the refusals of data that
// cannot be a loop.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "apps/cli_projects.h"

namespace {

namespace fs = std::filesystem;
using metabeam::testing::Result;
using metabeam::testing::Slurp;

const std::string kSensors = "Vs1,Vs2,Vs3,Vs4,Vs5,Vs6,Vs7";
const std::string kActuators = "Va1,Va2,Va3,Va4,Va5,Va6,Va7";
// The controller of the comparisons: the seed's target and damping, a gain well inside the limit.
const std::string kController = " --gain 4 --zeta 0.1 --fc-hz 500";

std::string Source(const std::string& relative) {
  return std::string(METABEAM_SOURCE_DIR) + "/" + relative;
}

class CliMeasuredTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("metabeam_cli_measured_" +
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

  // The seed plant file's 7×7 response as a measurement (metabeam's FRF CSV, 17 digits) on a
  // log grid START:STOP:COUNT.
  std::string Measure(const std::string& grid, const std::string& name = "g.csv") const {
    const Result r = Run("model " + Source("examples/ideal_plant_file.toml") + " --f-hz " + grid +
                         " --log --out " + Path(name));
    EXPECT_EQ(r.code, 0) << r.err;
    return Path(name);
  }

  nlohmann::json Json(const std::string& name) const {
    return nlohmann::json::parse(Slurp(dir_ / name));
  }

  // x_k/x_j of a transmissibility CSV: (f, ol, cl) rows as numbers.
  std::vector<std::vector<double>> Rows(const std::string& name) const {
    std::istringstream in(Slurp(dir_ / name));
    std::string line;
    std::getline(in, line);  // header
    std::vector<std::vector<double>> rows;
    while (std::getline(in, line)) {
      std::vector<double> row;
      std::istringstream fields(line);
      std::string field;
      while (std::getline(fields, field, ',')) row.push_back(std::stod(field));
      rows.push_back(row);
    }
    return rows;
  }

  // A one-line error naming every part, exit 2.
  void ExpectRefused(const Result& r, const std::vector<std::string>& parts) const {
    EXPECT_EQ(r.code, 2) << r.out << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    for (const auto& part : parts) EXPECT_NE(r.err.find(part), std::string::npos) << r.err;
  }

  fs::path dir_;
};

TEST_F(CliMeasuredTest, StabilityFromTheFrfAgreesWithTheEigenvalueRouteAndSaysHow) {
  const std::string frf = Measure("0.01:20000:3000");
  const Result data = Run("stability --frf " + frf + " --sensors " + kSensors + " --actuators " +
                          kActuators + kController + " --json " + Path("data.json"));
  ASSERT_EQ(data.code, 0) << data.err;
  EXPECT_NE(data.out.find("generalized Nyquist criterion on 3000 measured frequencies"),
            std::string::npos)
      << data.out;
  const Result eigen = Run("stability --plant " + Source("examples/ideal_plant.json") +
                           kController + " --json " + Path("eigen.json"));
  ASSERT_EQ(eigen.code, 0) << eigen.err;
  const nlohmann::json d = Json("data.json"), e = Json("eigen.json");
  EXPECT_EQ(d["method"], "nyquist");
  EXPECT_EQ(e["method"], "eigenvalues");
  EXPECT_EQ(d["status"], "stable");
  EXPECT_EQ(e["status"], "stable");
  EXPECT_EQ(d["gain_limit_status"], "found");
  EXPECT_TRUE(d["poles"].empty());
  EXPECT_NEAR(d["gain_scale_limit"].get<double>() / e["gain_scale_limit"].get<double>(), 1.0,
              0.005);
  // The plant file has no sensor high-pass: the loop goes unstable through s = 0 (a real pole),
  // seen at 0 Hz by both routes.
  EXPECT_EQ(d["crossing_hz"].get<double>(), 0.0);
  EXPECT_EQ(e["crossing_hz"].get<double>(), 0.0);
}

TEST_F(CliMeasuredTest, TransmissibilityFromTheFrfIsThePlantFilesOnTheMeasuredGrid) {
  // 2000 points resolve the loci near −1 (500 do not: the verdict is then undecided).
  const std::string frf = Measure("1:2000:2000");
  const Result data =
      Run("transmissibility --frf " + frf + kController + " --out " + Path("data.csv"));
  ASSERT_EQ(data.code, 0) << data.err;
  const Result eigen = Run("transmissibility --plant " + Source("examples/ideal_plant.json") +
                           kController + " --f-hz 1:2000:2000 --log --out " + Path("plant.csv"));
  ASSERT_EQ(eigen.code, 0) << eigen.err;
  const auto a = Rows("data.csv"), b = Rows("plant.csv");
  ASSERT_EQ(a.size(), 2000u);
  ASSERT_EQ(b.size(), 2000u);
  double worst = 0.0;
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_NEAR(a[k][0] / b[k][0], 1.0, 1e-15);
    const double ol =
        std::hypot(a[k][1] - b[k][1], a[k][2] - b[k][2]) / std::hypot(b[k][1], b[k][2]);
    const double cl =
        std::hypot(a[k][3] - b[k][3], a[k][4] - b[k][4]) / std::hypot(b[k][3], b[k][4]);
    worst = std::max({worst, ol, cl});
  }
  // The same G (printed to 17 digits), the same solve.
  EXPECT_LT(worst, 1e-12);
  // A measured loop has its own grid only.
  const Result grid =
      Run("transmissibility --frf " + frf + kController + " --f-hz 1:10:5 --out " + Path("x.csv"));
  EXPECT_EQ(grid.code, 2);
  EXPECT_NE(grid.err.find("--f-hz does not go with --frf"), std::string::npos) << grid.err;
}

TEST_F(CliMeasuredTest, AGridThatStopsBelowTheControllersCornerIsInsufficientData) {
  const std::string frf = Measure("0.01:300:2000");
  const Result r = Run("stability --frf " + frf + kController + " --json " + Path("s.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = Json("s.json");
  EXPECT_EQ(j["status"], "insufficient_data");
  EXPECT_EQ(j["stable"], false);
  EXPECT_EQ(j["gain_limit_status"], "insufficient_data");
  EXPECT_TRUE(j["crossing_hz"].is_null());
  EXPECT_NE(j["reason"].get<std::string>().find("Hz"), std::string::npos) << j.dump();
  // No transmissibility of a loop whose stability the data cannot decide.
  const Result t = Run("transmissibility --frf " + frf + kController + " --out " + Path("t.csv"));
  EXPECT_EQ(t.code, 4) << t.err;
  EXPECT_FALSE(fs::exists(Path("t.csv")));
}

TEST_F(CliMeasuredTest, DataThatCannotBeALoopIsRefusedNamingTheFileAndTheChannel) {
  const std::string frf = Measure("1:2000:200");
  const std::string out = " --json " + Path("s.json");
  // A channel the file does not hold.
  ExpectRefused(Run("stability --frf " + frf + " --sensors Vs1,Vs9" + kController + out),
                {"g.csv", "Vs9"});
  // Sensors and actuators that do not pair.
  ExpectRefused(Run("stability --frf " + frf + " --sensors Vs1,Vs2,Vs3 --actuators Va1,Va2" +
                    kController + out),
                {"g.csv", "3 outputs and 2 inputs"});
  // A repeated frequency and a value that is not a number, in copies of the file.
  const std::string text = Slurp(frf);
  std::vector<std::string> lines;
  {
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) lines.push_back(line);
  }
  size_t first = 0;
  while (lines[first].rfind("#", 0) == 0) ++first;
  auto write = [&](const std::string& name, const std::vector<std::string>& body) {
    std::ofstream f(Path(name));
    for (const auto& l : body) f << l << "\n";
  };
  std::vector<std::string> repeated = lines;
  repeated.insert(repeated.begin() + static_cast<long>(first) + 5, lines[first + 4]);
  write("repeated.csv", repeated);
  ExpectRefused(Run("stability --frf " + Path("repeated.csv") + kController + out),
                {"repeated.csv"});
  std::vector<std::string> nan = lines;
  std::string& row = nan[first + 10];
  const size_t comma = row.find(',', row.find(',') + 1);  // the second field: re(Vs1/Va1)... im
  row = row.substr(0, row.find(',') + 1) + "nan" + row.substr(comma);
  write("nan.csv", nan);
  ExpectRefused(Run("stability --frf " + Path("nan.csv") + kController + out), {"nan.csv"});
  // --sensors without --frf.
  ExpectRefused(Run("stability --plant " + Source("examples/ideal_plant.json") + " --sensors Vs1" +
                    kController),
                {"--sensors needs --frf"});
  EXPECT_FALSE(fs::exists(Path("s.json")));
}

TEST_F(CliMeasuredTest, RunOnTheRigExampleComparesTheMeasuredClosedLoopWithItsPrediction) {
  // One target (the designs are most of a run's time), and analysis points, which a measured
  // plant does not use.
  std::string text = Slurp(Source("examples/rig.toml"));
  const std::string targets = "targets_hz = [500.0, 250.0, 120.0, 40.0]";
  ASSERT_NE(text.find(targets), std::string::npos);
  text.replace(text.find(targets), targets.size(), "targets_hz = [500.0]\npoints = 999");
  for (const char* file : {"rig/open_loop.uff", "rig/closed_loop.uff"}) {
    const size_t at = text.find(file);
    ASSERT_NE(at, std::string::npos);
    text.replace(at, std::string(file).size(), Source(std::string("examples/") + file));
  }
  {
    std::ofstream f(Path("rig.toml"));
    f << text;
  }
  const Result r =
      Run("run " + Path("rig.toml") + " --out " + Path("out") + " --json " + Path("summary.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("no model (analysed on the measured grid)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("measured    closed loop vs prediction"), std::string::npos) << r.out;
  // The grid is the measurement's: a project's analysis points get a note, not a resampling.
  EXPECT_NE(r.err.find("analysis.points not used"), std::string::npos) << r.err;
  const nlohmann::json s = Json("summary.json");
  EXPECT_EQ(s["method"], "nyquist");
  EXPECT_EQ(s["stable"], true);
  EXPECT_EQ(s["gain_limit_status"], "found");
  EXPECT_TRUE(s["states"].is_null());
  const nlohmann::json& m = s["measured"]["closed_loop"];
  ASSERT_TRUE(m.is_object()) << s.dump(1);
  // The rig's files hold 0.5 % noise (examples/rig/README.md): the prediction from the measured
  // open loop stays within a fraction of a decibel RMS, a few dB at the deepest points.
  EXPECT_GT(m["rms_db_error"].get<double>(), 0.0);
  EXPECT_LT(m["rms_db_error"].get<double>(), 0.3);
  EXPECT_LT(m["max_db_error"].get<double>(), 3.0);
  EXPECT_NEAR(m["band_hz"][0].get<double>(), 0.1, 1e-6);
  EXPECT_NEAR(m["band_hz"][1].get<double>(), 2000.0, 1e-3);
  EXPECT_EQ(m["sensors"].size(), 7u);
  EXPECT_NE(s["experiment"]["status"].get<std::string>().find("skipped"), std::string::npos);
  EXPECT_TRUE(fs::exists(Path("out/measured_closed_loop.csv")));
  EXPECT_FALSE(fs::exists(Path("out/plant.json")));
  const std::string html = Slurp(dir_ / "out" / "report.html");
  EXPECT_NE(html.find("Measured closed loop against prediction"), std::string::npos);
}

TEST_F(CliMeasuredTest, WithModelFitTheMeasurementIsFittedAndHasPoles) {
  // Three cells of the seed plant file's response: a fit small enough for every build tree.
  const std::string frf = Measure("1:2000:400");
  {
    std::ofstream f(Path("fit.toml"));
    f << "[plant]\nfrf = \"" << frf << "\"\nsensors = [\"Vs1\", \"Vs2\", \"Vs3\"]\n"
      << "actuators = [\"Va1\", \"Va2\", \"Va3\"]\nmodel = \"fit\"\n";
  }
  const Result r = Run("modes " + Path("fit.toml") + " --json " + Path("m.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("fitted ("), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("fitted by vector fitting"), std::string::npos) << r.err;
  const nlohmann::json j = Json("m.json");
  EXPECT_FALSE(j["frequencies_hz"].empty()) << j.dump();
}

TEST_F(CliMeasuredTest, AProjectsMeasuredFileWhoseChannelsDoNotMatchIsRefusedAtItsKey) {
  const std::string frf = Measure("1:2000:200");
  {
    std::ofstream f(Path("p.toml"));
    f << "[plant]\nfrf = \"" << frf << "\"\nsensors = [\"Vs1\", \"Vs2\", \"Vs8\"]\n"
      << "actuators = [\"Va1\", \"Va2\", \"Va3\"]\n";
  }
  ExpectRefused(Run("run " + Path("p.toml") + " --out " + Path("out")),
                {"p.toml:2", "plant.frf", "g.csv", "Vs8"});
  EXPECT_FALSE(fs::exists(Path("out")));
  // Something that needs a state space, on a plant without one.
  {
    std::ofstream f(Path("q.toml"));
    f << "[plant]\nfrf = \"" << frf << "\"\n";
  }
  ExpectRefused(Run("simulate " + Path("q.toml") + " --out " + Path("sim.csv")),
                {"q.toml", "plant.model = \"fit\""});
  ExpectRefused(Run("modes " + Path("q.toml")), {"q.toml", "plant.model = \"fit\""});
  // A measured closed loop on another grid than the measured plant's: refused at its key,
  // before the designs.
  std::string rig = Slurp(Source("examples/rig.toml"));
  rig.replace(rig.find("rig/open_loop.uff"), std::string("rig/open_loop.uff").size(),
              Source("examples/rig/open_loop.uff"));
  const std::string closed = "closed_loop = \"rig/closed_loop.uff\"";
  ASSERT_NE(rig.find(closed), std::string::npos);
  rig.replace(rig.find(closed), closed.size(), "closed_loop = \"" + frf + "\"");
  {
    std::ofstream f(Path("rig.toml"));
    f << rig;
  }
  // (`run` prints its stages on stderr before the error line.)
  const Result bad = Run("run " + Path("rig.toml") + " --out " + Path("out"));
  EXPECT_EQ(bad.code, 2) << bad.err;
  const std::string last = bad.err.substr(bad.err.rfind("metabeam: "));
  for (const char* part : {"rig.toml:", "measured.closed_loop", "not the measured plant's"})
    EXPECT_NE(last.find(part), std::string::npos) << bad.err;
  EXPECT_EQ(bad.err.find("designs at"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(Path("out")));
}

}  // namespace
