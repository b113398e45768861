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

namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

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

// `text` with every run of digits and points that follows `after` replaced by "T".
std::string MaskNumbersAfter(const std::string& text, const std::string& after) {
  std::string out;
  size_t from = 0;
  for (size_t at = text.find(after); at != std::string::npos; at = text.find(after, from)) {
    size_t end = at + after.size();
    out.append(text, from, end - from);
    while (end < text.size() &&
           (std::isdigit(static_cast<unsigned char>(text[end])) != 0 || text[end] == '.'))
      ++end;
    out += 'T';
    from = end;
  }
  out.append(text, from, std::string::npos);
  return out;
}

// report.html without what measures time: the footer's time per stage and the simulation's
// speed against real time. (A footer stage reads "plant 0.01 s;".)
std::string WithoutStageTimes(const std::string& html) {
  std::string masked = MaskNumbersAfter(html, "real time)</td><td class=\"num\">");
  // In the footer every number is a time.
  const size_t start = masked.find("<footer>"), end = masked.find("</footer>");
  for (size_t k = start; start != std::string::npos && k < end && k < masked.size(); ++k)
    if (std::isdigit(static_cast<unsigned char>(masked[k])) != 0) masked[k] = '0';
  return masked;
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

TEST_F(CliDeterminismTest, RunTwiceWritesIdenticalDataFiles) {
  // The plant-file project with its sampled-data experiment (random excitation, parallel
  // segments), designs at every target and the sweeps.
  const std::string project = METABEAM_SOURCE_DIR "/examples/seed_plant_file.toml";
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
