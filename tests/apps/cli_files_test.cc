// End-to-end tests of what metabeam promises about files (docs/reliability.md, "Files"): outputs
// never replace special files or inputs, a report never deletes what it did not write, inputs
// are read only from regular files, and an interrupted run leaves no temporaries.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "apps/cli_projects.h"

namespace {

namespace fs = std::filesystem;

// Every command here either fails up front or runs a short study; none takes a minute, so
// `timeout` turns a hang (the defect some of these tests guard against) into a failure.
constexpr int kCommandTimeoutS = 120;
// How long a run may take to reach its report stage, and a killed run to end.
constexpr auto kReachReportStage = std::chrono::seconds(120);
constexpr auto kEndAfterSignal = std::chrono::seconds(30);

using metabeam::testing::Result;
using metabeam::testing::Slurp;

class CliFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("metabeam_cli_files_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // A copy of the examples, so that the tests may try to overwrite them.
    fs::copy(METABEAM_SOURCE_DIR "/examples/seed.toml", dir_ / "seed.toml");
    // One design target: these tests are about files and signals, not the study.
    std::ofstream(dir_ / "plant_project.toml") << metabeam::testing::WithTargets(
        Slurp(METABEAM_SOURCE_DIR "/examples/ideal_plant_file.toml"), "500.0");
    fs::copy(METABEAM_SOURCE_DIR "/examples/ideal_plant.json", dir_ / "ideal_plant.json");
  }
  void TearDown() override { fs::remove_all(dir_); }

  Result Run(const std::string& args) const {
    const std::string cmd = "timeout " + std::to_string(kCommandTimeoutS) + " " +
                            std::string(METABEAM_CLI) + " " + args + " >" + Path("stdout") + " 2>" +
                            Path("stderr");
    const int status = std::system(cmd.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, Slurp(dir_ / "stdout"),
            Slurp(dir_ / "stderr")};
  }

  // Runs `args` and expects exit code 2 with each of `needles` in the one-line message.
  void ExpectRefused(const std::string& args, const std::vector<std::string>& needles) const {
    const Result r = Run(args);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.err;
    for (const std::string& needle : needles)
      EXPECT_NE(r.err.find(needle), std::string::npos) << needle << " in: " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  // Names of the entries of the test folder that look like temporaries of a write.
  std::vector<std::string> Temporaries() const {
    std::vector<std::string> found;
    for (const auto& e : fs::recursive_directory_iterator(dir_)) {
      const std::string name = e.path().filename().string();
      if (name.find(".tmp-") != std::string::npos || name.find(".old-") != std::string::npos)
        found.push_back(e.path().string());
    }
    return found;
  }

  fs::path dir_;
};

TEST_F(CliFilesTest, AnOutputThatIsACharacterDeviceIsWrittenThroughAndStaysADevice) {
  const Result r = Run("export " + Path("seed.toml") + " --out /dev/null");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
}

TEST_F(CliFilesTest, AnOutputThatIsAFifoIsWrittenThroughToItsReader) {
  ASSERT_EQ(::mkfifo(Path("pipe").c_str(), 0600), 0);
  // The reader copies the FIFO into a file; it waits for the writer, so it starts first.
  const std::string reader = "timeout " + std::to_string(kCommandTimeoutS) + " cat " +
                             Path("pipe") + " > " + Path("copy.json") + " &";
  ASSERT_EQ(std::system(reader.c_str()), 0);
  // The command may open the FIFO before cat does: it is then refused, and tried again.
  Result r;
  for (int attempt = 0; attempt < 50; ++attempt) {
    r = Run("export " + Path("seed.toml") + " --out " + Path("pipe"));
    if (r.code == 0 || r.err.find("no process is reading it") == std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::is_fifo(Path("pipe")));
  // cat ends when the writer closes the FIFO.
  for (int k = 0; k < 100 && Slurp(Path("copy.json")).find("\"cells\"") == std::string::npos; ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_NE(Slurp(Path("copy.json")).find("\"cells\""), std::string::npos);
}

TEST_F(CliFilesTest, AnOutputFifoWithoutAReaderIsRefusedWithoutHanging) {
  ASSERT_EQ(::mkfifo(Path("pipe").c_str(), 0600), 0);
  ExpectRefused("export " + Path("seed.toml") + " --out " + Path("pipe"),
                {"'" + Path("pipe") + "'", "no process is reading it"});
  EXPECT_TRUE(fs::is_fifo(Path("pipe")));
}

TEST_F(CliFilesTest, AnOutputLinkIsFollowedAndADanglingOneIsRefused) {
  fs::create_directories(dir_ / "real");
  fs::create_symlink(dir_ / "real/bank.json", dir_ / "link.json");
  // Dangling: refused, and nothing is created behind it.
  ExpectRefused("export " + Path("seed.toml") + " --out " + Path("link.json"),
                {"'" + Path("link.json") + "'", "does not exist"});
  EXPECT_FALSE(fs::exists(dir_ / "real/bank.json"));
  // Once the target exists, it is replaced and the link stays a link.
  std::ofstream(Path("real/bank.json")) << "old";
  const Result r = Run("export " + Path("seed.toml") + " --out " + Path("link.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::is_symlink(dir_ / "link.json"));
  EXPECT_NE(Slurp(dir_ / "real/bank.json").find("\"cells\""), std::string::npos);
}

TEST_F(CliFilesTest, FoldersAndMissingFoldersAreRefusedAsOutputsBeforeAnyWork) {
  fs::create_directories(dir_ / "folder");
  ExpectRefused("export " + Path("seed.toml") + " --out " + Path("folder"),
                {"'" + Path("folder") + "'", "a folder"});
  ExpectRefused("modes " + Path("seed.toml") + " --json " + Path("nodir/m.json"),
                {"'" + Path("nodir/m.json") + "'", "does not exist"});
  EXPECT_FALSE(fs::exists(dir_ / "nodir"));
}

TEST_F(CliFilesTest, AnOutputThatIsAnInputIsRefusedNamingBoth) {
  const std::string before = Slurp(Path("seed.toml"));
  ExpectRefused("export " + Path("seed.toml") + " --out " + Path("seed.toml"),
                {"'" + Path("seed.toml") + "'", "the same file as the input"});
  // Through a hard link and a symbolic link.
  fs::create_hard_link(dir_ / "seed.toml", dir_ / "hard.toml");
  fs::create_symlink(dir_ / "seed.toml", dir_ / "soft.toml");
  ExpectRefused("export " + Path("seed.toml") + " --out " + Path("hard.toml"),
                {"'" + Path("hard.toml") + "'", "the input '" + Path("seed.toml") + "'"});
  ExpectRefused("modes " + Path("seed.toml") + " --json " + Path("soft.toml"),
                {"the input '" + Path("seed.toml") + "'"});
  EXPECT_EQ(Slurp(Path("seed.toml")), before);
  // The plant file of a project, and --plant.
  const std::string plant = Slurp(Path("ideal_plant.json"));
  ExpectRefused("model " + Path("plant_project.toml") + " --out " + Path("ideal_plant.json"),
                {"the input '" + Path("ideal_plant.json") + "'"});
  ExpectRefused("stability --plant " + Path("ideal_plant.json") +
                    " --gain 1 --zeta 0.1 --fc-hz 500 --json " + Path("ideal_plant.json"),
                {"the input '" + Path("ideal_plant.json") + "'"});
  EXPECT_EQ(Slurp(Path("ideal_plant.json")), plant);
  // A measurement file.
  ASSERT_EQ(
      Run("model " + Path("plant_project.toml") + " --f-hz 10:1000:20 --out " + Path("frf.csv"))
          .code,
      0);
  const std::string frf = Slurp(Path("frf.csv"));
  ExpectRefused("convert " + Path("frf.csv") + " " + Path("frf.csv"),
                {"the input '" + Path("frf.csv") + "'"});
  ExpectRefused(
      "identify " + Path("frf.csv") + " --out " + Path("fit.json") + " --json " + Path("frf.csv"),
      {"the input '" + Path("frf.csv") + "'"});
  EXPECT_EQ(Slurp(Path("frf.csv")), frf);
  // Two outputs naming the same file, also inside an output folder.
  ExpectRefused(
      "model " + Path("seed.toml") + " --out " + Path("m.json") + " --json " + Path("m.json"),
      {"the same file"});
  fs::create_directories(dir_ / "sweep");
  ExpectRefused("sweep " + Path("seed.toml") + " --gain 1 --zeta 0.1 --out " + Path("sweep") +
                    " --json " + Path("sweep/sweep.json"),
                {"the same file"});
  // An output folder that is a file.
  ExpectRefused("simulate " + Path("seed.toml") + " --out " + Path("seed.toml"),
                {"'" + Path("seed.toml") + "'", "not a folder"});
}

TEST_F(CliFilesTest, AProjectOrPlantThatIsADeviceOrFifoIsRefusedWithoutHanging) {
  ExpectRefused("modes /dev/zero", {"'/dev/zero'", "a character device"});
  ExpectRefused("stability --plant /dev/urandom --gain 1 --zeta 0.1 --fc-hz 500",
                {"'/dev/urandom'", "a character device"});
  ASSERT_EQ(::mkfifo(Path("pipe.toml").c_str(), 0600), 0);
  ExpectRefused("modes " + Path("pipe.toml"), {"a FIFO"});
  // A project whose plant file is a device.
  std::ofstream(Path("zero.toml")) << "[plant]\nfile = \"/dev/zero\"\n";
  ExpectRefused("modes " + Path("zero.toml"), {"'/dev/zero'", "a character device"});
  fs::create_symlink("/dev/zero", dir_ / "zero.csv");
  ExpectRefused("identify " + Path("zero.csv") + " --out " + Path("x.json"),
                {"a character device"});
}

TEST_F(CliFilesTest, ARunNeverDeletesWhatItsEarlierReportDidNotWrite) {
  const std::string run =
      "run " + Path("plant_project.toml") + " --no-experiment --out " + Path("rep");
  ASSERT_EQ(Run(run).code, 0);
  // The marker lists what the report wrote.
  const std::string marker = Slurp(Path("rep/.metabeam-report"));
  EXPECT_NE(marker.find("file: report.html"), std::string::npos) << marker;
  EXPECT_NE(marker.find("file: .metabeam-report"), std::string::npos) << marker;
  std::ofstream(Path("rep/notes.txt")) << "my notes";
  fs::create_directories(dir_ / "rep/mydata");
  std::ofstream(Path("rep/mydata/x.csv")) << "1,2";
  ExpectRefused(run, {"'" + Path("rep") + "'", "mydata/", "notes.txt"});
  EXPECT_EQ(Slurp(Path("rep/notes.txt")), "my notes");
  EXPECT_TRUE(fs::exists(dir_ / "rep/mydata/x.csv"));
  // Without them the report is replaced as before.
  fs::remove(dir_ / "rep/notes.txt");
  fs::remove_all(dir_ / "rep/mydata");
  const Result again = Run(run);
  EXPECT_EQ(again.code, 0) << again.err;
  EXPECT_TRUE(Temporaries().empty());
}

TEST_F(CliFilesTest, AReportWithAnOldMarkerIsReplacedOnlyIfItHoldsNothingElse) {
  const std::string run =
      "run " + Path("plant_project.toml") + " --no-experiment --out " + Path("rep");
  ASSERT_EQ(Run(run).code, 0);
  // The marker as reports wrote it before it listed their files.
  std::ofstream(Path("rep/.metabeam-report"))
      << "This folder is a report of metabeam run; the next run into it replaces it.\n";
  ASSERT_EQ(Run(run).code, 0);
  std::ofstream(Path("rep/.metabeam-report"))
      << "This folder is a report of metabeam run; the next run into it replaces it.\n";
  std::ofstream(Path("rep/thesis.tex")) << "years of work";
  ExpectRefused(run, {"thesis.tex"});
  EXPECT_TRUE(fs::exists(dir_ / "rep/thesis.tex"));
}

TEST_F(CliFilesTest, EveryOutputIsCheckedBeforeTheRunStarts) {
  const std::string run =
      "run " + Path("plant_project.toml") + " --no-experiment --out " + Path("rep");
  ASSERT_EQ(Run(run).code, 0);
  const std::string before = Slurp(Path("rep/summary.json"));
  const Result r = Run(run + " --json " + Path("nodir/x.json"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("nodir"), std::string::npos) << r.err;
  // Refused before the study: no stage ran, and the report is the earlier one.
  EXPECT_EQ(r.err.find("[1/"), std::string::npos) << r.err;
  EXPECT_EQ(Slurp(Path("rep/summary.json")), before);
  // A project inside the report folder would be deleted with it.
  fs::copy(dir_ / "plant_project.toml", dir_ / "rep/p.toml");
  fs::copy(dir_ / "ideal_plant.json", dir_ / "rep/ideal_plant.json",
           fs::copy_options::overwrite_existing);
  ExpectRefused("run " + Path("rep/p.toml") + " --out " + Path("rep"), {"inside"});
  // So would a JSON summary written into it.
  ExpectRefused(run + " --json " + Path("rep/again.json"), {"would be inside it"});
  EXPECT_EQ(Slurp(Path("rep/summary.json")), before);
}

// Starts `run` into rep/, sends `sig` once its temporary report folder exists, and returns the
// exit status (-1 if the folder never appeared before the run ended by itself).
int InterruptRun(const fs::path& dir, int sig, std::string* err) {
  const std::string out = (dir / "int.out").string(), errors = (dir / "int.err").string();
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(errors.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(o, STDOUT_FILENO);
    ::dup2(e, STDERR_FILENO);
    const std::string project = (dir / "plant_project.toml").string();
    const std::string rep = (dir / "rep").string();
    ::execl(METABEAM_CLI, METABEAM_CLI, "run", project.c_str(), "--no-experiment", "--out",
            rep.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  const auto start = std::chrono::steady_clock::now();
  bool sent = false;
  int status = 0;
  while (true) {
    const pid_t done = ::waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    const auto waited = std::chrono::steady_clock::now() - start;
    if (!sent) {
      for (const auto& e : fs::directory_iterator(dir)) {
        if (e.path().filename().string().rfind("rep.tmp-", 0) == 0) {
          ::kill(pid, sig);
          sent = true;
          break;
        }
      }
      if (!sent && waited > kReachReportStage) {
        ::kill(pid, SIGKILL);
        ::waitpid(pid, &status, 0);
        ADD_FAILURE() << "the run did not reach its report stage";
        return -1;
      }
    } else if (waited > kReachReportStage + kEndAfterSignal) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      ADD_FAILURE() << "the run did not end after the signal";
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  *err = Slurp(errors);
  if (!sent) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

TEST_F(CliFilesTest, AnInterruptedRunRemovesItsTemporaryReportAndExitsWithTheSignalsCode) {
  for (const auto& [sig, code, name] :
       {std::tuple{SIGINT, 130, "SIGINT"}, std::tuple{SIGTERM, 143, "SIGTERM"}}) {
    // The report stage is short; a run that finishes before the folder is seen is tried again.
    std::string err;
    int status = -1;
    for (int attempt = 0; attempt < 5 && status == -1; ++attempt) {
      fs::remove_all(dir_ / "rep");
      status = InterruptRun(dir_, sig, &err);
      if (::testing::Test::HasFailure()) return;
    }
    EXPECT_EQ(status, code) << name << ": " << err;
    EXPECT_NE(err.find(std::string("metabeam: interrupted (") + name + ")"), std::string::npos)
        << err;
    EXPECT_NE(err.find("removed the unfinished rep.tmp-"), std::string::npos) << err;
    EXPECT_TRUE(Temporaries().empty()) << Temporaries().front();
  }
}

}  // namespace
