// The command-line tool gives the same files for the same input: a run repeated, and a sweep on
// one thread and on two.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "apps/cli_projects.h"

namespace {

namespace fs = std::filesystem;

using metabeam::testing::Slurp;

// The names of the entries of a folder.
std::set<std::string> Entries(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
  return names;
}

// summary.json without the time each stage took (the only field that may differ).
nlohmann::json WithoutTimings(nlohmann::json j) {
  j.erase("timings");
  return j;
}

// Whether `c` may belong to a printed number ("12", "0.25", "1.5e+03").
bool InNumber(char c) {
  return std::isdigit(static_cast<unsigned char>(c)) != 0 || c == '.' || c == 'e' || c == '+' ||
         c == '-';
}

// `text` from `from` to `to` with every number replaced by "T": a number starts with a digit and
// runs on through digits, points and exponents, so "9.87" and "10.12" mask alike.
std::string MaskNumbers(const std::string& text, size_t from, size_t to) {
  std::string out(text, 0, from);
  for (size_t k = from; k < to && k < text.size();) {
    if (std::isdigit(static_cast<unsigned char>(text[k])) == 0) {
      out += text[k++];
      continue;
    }
    while (k < to && k < text.size() && InNumber(text[k])) ++k;
    out += 'T';
  }
  if (to < text.size()) out.append(text, to, std::string::npos);
  return out;
}

// report.html without what measures time: the footer's time per stage ("plant 0.01 s;") and the
// simulation's speed against real time.
std::string WithoutStageTimes(std::string html) {
  const std::string speed = "real time)</td><td class=\"num\">";
  for (size_t at = html.find(speed); at != std::string::npos; at = html.find(speed, at + 1)) {
    const size_t start = at + speed.size();
    html = MaskNumbers(html, start, html.find('<', start));
  }
  const size_t start = html.find("<footer>"), end = html.find("</footer>");
  if (start != std::string::npos && end != std::string::npos) html = MaskNumbers(html, start, end);
  return html;
}

class CliDeterminismTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("metabeam_det_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Runs the tool with `env` (assignments) and `args`; returns the exit code.
  int Run(const std::string& env, const std::string& args) const {
    const std::string cmd = env + " " + std::string(METABEAM_CLI) + " " + args + " >" +
                            (dir_ / "stdout").string() + " 2>" + (dir_ / "stderr").string();
    const int status = std::system(cmd.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::string Err() const { return Slurp(dir_ / "stderr"); }
  fs::path Path(const std::string& name) const { return dir_ / name; }

  fs::path dir_;
};

TEST(CliDeterminismMaskTest, TimesOfAnyWidthMaskAlikeAndNothingElseIsMasked) {
  const std::string row = "<td>loop simulation (× real time)</td><td class=\"num\">";
  EXPECT_EQ(WithoutStageTimes(row + "987</td><footer> plant 9.87 s;</footer>"),
            WithoutStageTimes(row + "1.23e+03</td><footer> plant 10.12 s;</footer>"));
  EXPECT_NE(WithoutStageTimes("<td>10.22</td><footer> plant 1.00 s;</footer>"),
            WithoutStageTimes("<td>10.23</td><footer> plant 1.00 s;</footer>"));
}

TEST_F(CliDeterminismTest, RunTwiceWritesIdenticalDataFiles) {
  // The plant-file project with its sampled-data experiment (random excitation, parallel
  // segments), designs at two targets (designed in parallel) and the sweeps.
  std::ofstream(Path("two.toml")) << metabeam::testing::WithTargets(
      Slurp(METABEAM_SOURCE_DIR "/examples/ideal_plant_file.toml"), "500.0, 120.0");
  fs::copy(METABEAM_SOURCE_DIR "/examples/ideal_plant.json", Path("ideal_plant.json"));
  const std::string project = Path("two.toml").string();
  ASSERT_EQ(Run("", "run " + project + " --out " + Path("a").string()), 0) << Err();
  ASSERT_EQ(Run("", "run " + project + " --out " + Path("b").string()), 0) << Err();
  const std::set<std::string> names = Entries(Path("a"));
  ASSERT_EQ(names, Entries(Path("b")));
  ASSERT_TRUE(names.count("data.mat") && names.count("summary.json") && names.count("report.html"));
  for (const std::string& name : names) {
    const std::string a = Slurp(Path("a") / name), b = Slurp(Path("b") / name);
    if (name == "summary.json") {
      EXPECT_EQ(WithoutTimings(nlohmann::json::parse(a)), WithoutTimings(nlohmann::json::parse(b)));
    } else if (name == "report.html") {
      EXPECT_TRUE(WithoutStageTimes(a) == WithoutStageTimes(b)) << "report.html";
    } else {
      EXPECT_TRUE(a == b) << name << " differs between two runs";
    }
  }
}

TEST_F(CliDeterminismTest, ASweepOnOneAndOnTwoThreadsWritesIdenticalFiles) {
  const std::string args = std::string("sweep ") + METABEAM_SOURCE_DIR +
                           "/examples/seed.toml --gain 1:8:4 --zeta 0.05,0.1 --curves --out ";
  ASSERT_EQ(Run("OMP_NUM_THREADS=1", args + Path("one").string()), 0) << Err();
  ASSERT_EQ(Run("OMP_NUM_THREADS=2", args + Path("two").string()), 0) << Err();
  const std::set<std::string> names = Entries(Path("one"));
  ASSERT_EQ(names, (std::set<std::string>{"curves.csv", "sweep.csv", "sweep.json"}));
  ASSERT_EQ(names, Entries(Path("two")));
  for (const std::string& name : names) {
    EXPECT_TRUE(Slurp(Path("one") / name) == Slurp(Path("two") / name)) << name;
  }
}

}  // namespace
