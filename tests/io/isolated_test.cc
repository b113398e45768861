// The child process that MAT v7.3 files are read in (src/io/internal/isolated.h).

#include "io/internal/isolated.h"

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <thread>

namespace metabeam::io::internal {
namespace {

using Kind = IsolatedFailure::Kind;
using std::chrono::seconds;

// How RunIsolated ended, as a failure (kind kFailed with message "returned" if it returned).
IsolatedFailure Outcome(const std::function<std::string()>& work, seconds limit,
                        size_t max_bytes = 1 << 20) {
  try {
    RunIsolated(work, limit, max_bytes);
  } catch (const IsolatedFailure& f) {
    return f;
  }
  return {Kind::kFailed, "returned", 0};
}

TEST(IsolatedTest, ReturnsTheChildsBytesExactly) {
  std::string bytes(200000, '\0');
  for (size_t k = 0; k < bytes.size(); ++k) bytes[k] = static_cast<char>(k * 7 + 3);
  EXPECT_EQ(RunIsolated([&] { return bytes; }, seconds(60), bytes.size()), bytes);
  EXPECT_EQ(RunIsolated([] { return std::string(); }, seconds(60), 0), "");
}

TEST(IsolatedTest, PassesTheChildsExceptionsOnByKind) {
  IsolatedFailure f =
      Outcome([]() -> std::string { throw std::invalid_argument("bad field x = 3"); }, seconds(60));
  EXPECT_EQ(f.kind, Kind::kRefused);
  EXPECT_EQ(f.message, "bad field x = 3");
  f = Outcome([]() -> std::string { throw std::runtime_error("no convergence"); }, seconds(60));
  EXPECT_EQ(f.kind, Kind::kFailed);
  EXPECT_EQ(f.message, "no convergence");
}

TEST(IsolatedTest, AChildThatDiesIsReportedWithItsSignal) {
  const IsolatedFailure f = Outcome([]() -> std::string { std::abort(); }, seconds(60));
  EXPECT_EQ(f.kind, Kind::kCrashed);
  EXPECT_EQ(f.signal, SIGABRT);
  EXPECT_EQ(SignalName(f.signal), "SIGABRT");
}

TEST(IsolatedTest, AChildThatHangsIsKilledAtTheLimit) {
  const auto start = std::chrono::steady_clock::now();
  const IsolatedFailure f = Outcome(
      []() -> std::string {
        std::this_thread::sleep_for(seconds(30));
        return "late";
      },
      seconds(1));
  EXPECT_EQ(f.kind, Kind::kTimedOut);
  EXPECT_LT(std::chrono::steady_clock::now() - start, seconds(20));
}

TEST(IsolatedTest, AResultLargerThanAllowedIsRefused) {
  const IsolatedFailure f = Outcome([] { return std::string(5000, 'x'); }, seconds(60), 100);
  EXPECT_EQ(f.kind, Kind::kFailed);
  EXPECT_NE(f.message.find("100 bytes"), std::string::npos) << f.message;
}

}  // namespace
}  // namespace metabeam::io::internal
