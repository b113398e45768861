#include "metabeam/io/temporary_paths.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "testing/temp_dir.h"

namespace metabeam::io {
namespace {

namespace fs = std::filesystem;

// The child ends at once on the signal; if it is still there after a minute, it ends itself.
constexpr int kChildSleepS = 60;

// Runs `body` in a child process that installs the cleanup and then sends itself `sig`;
// returns the child's exit code (-1 if it was killed by the signal instead).
template <typename Body>
int ExitCodeAfterSignal(int sig, Body body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    InstallInterruptCleanup("test");
    body();
    ::kill(::getpid(), sig);
    for (int k = 0; k < kChildSleepS; ++k) ::sleep(1);
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(TemporaryPathsTest, AnInterruptRemovesEveryRegisteredPathAndExitsWithTheSignalsCode) {
  testing::TempDir dir("metabeam_temporary");
  const std::string folder = dir / "rep.tmp-1", file = dir / "out.json.tmp-1",
                    done = dir / "done.json.tmp-1", kept = dir / "kept.txt";
  const int code = ExitCodeAfterSignal(SIGTERM, [&] {
    fs::create_directories(folder + "/sub");
    std::ofstream(folder + "/sub/a.csv") << "1";
    std::ofstream(file) << "{}";
    std::ofstream(kept) << "not registered";
    RegisterTemporaryPath(folder);
    RegisterTemporaryPath(file);
    // A guard that ended unregistered its path: it is left alone.
    std::ofstream(done) << "renamed into place";
    { const TemporaryPathGuard guard(done); }
  });
  EXPECT_EQ(code, 128 + SIGTERM);
  EXPECT_FALSE(fs::exists(folder));
  EXPECT_FALSE(fs::exists(file));
  EXPECT_TRUE(fs::exists(done));
  EXPECT_TRUE(fs::exists(kept));
}

TEST(TemporaryPathsTest, SigintExitsWith130) {
  EXPECT_EQ(ExitCodeAfterSignal(SIGINT, [] {}), 128 + SIGINT);
}

}  // namespace
}  // namespace metabeam::io
