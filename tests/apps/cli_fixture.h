#pragma once
// The fixture of the command-line tests: a private folder per test, a runner that captures the
// exit code and both streams, and the readers the tests share.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "apps/cli_projects.h"

namespace metabeam::testing {

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // Named after the test and the process, so that concurrent suites (two build trees, or the
    // release and sanitizer runs) never share a folder.
    dir_ = std::filesystem::temp_directory_path() /
           ("metabeam_cli_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  Result Run(const std::string& args) const {
    const std::string cmd = std::string(METABEAM_CLI) + " " + args + " >" +
                            (dir_ / "stdout").string() + " 2>" + (dir_ / "stderr").string();
    const int status = std::system(cmd.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, Slurp(dir_ / "stdout"),
            Slurp(dir_ / "stderr")};
  }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  // The header and the rows (fields as text) of a CSV file in the test folder.
  struct Csv {
    std::string header;
    std::vector<std::vector<std::string>> rows;
  };
  Csv ReadCsv(const std::string& name) const {
    Csv csv;
    std::ifstream in(Path(name));
    std::getline(in, csv.header);
    for (std::string line; std::getline(in, line);) {
      std::vector<std::string> fields;
      std::stringstream ss(line);
      for (std::string x; std::getline(ss, x, ',');) fields.push_back(x);
      csv.rows.push_back(std::move(fields));
    }
    return csv;
  }

  // Runs `args` and expects exit code 2 with `needle` in the one-line message.
  void ExpectBadInput(const std::string& args, const std::string& needle) const {
    const Result r = Run(args);
    EXPECT_EQ(r.code, 2) << args;
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }

  static std::string Plant() { return METABEAM_SOURCE_DIR "/examples/ideal_plant.json"; }

  std::filesystem::path dir_;
};

}  // namespace metabeam::testing
