#include "io/internal/isolated.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <string>

#include "io/internal/write_all.h"

namespace metabeam::io::internal {
namespace {

// The first byte of what the child writes: how the work ended.
constexpr char kResult = 'R', kRefused = 'I', kFailed = 'E';

[[noreturn]] void RunChild(const std::function<std::string()>& work, int fd) {
  ::signal(SIGINT, SIG_DFL);
  ::signal(SIGTERM, SIG_DFL);
  std::string out;
  try {
    out = kResult + work();
  } catch (const std::invalid_argument& e) {
    out = std::string(1, kRefused) + e.what();
  } catch (const std::exception& e) {
    out = std::string(1, kFailed) + e.what();
  } catch (...) {
    out = std::string(1, kFailed) + "unknown exception";
  }
  WriteAll(fd, out.data(), out.size());
  ::close(fd);
  ::_exit(0);
}

// Kills and reaps the child (on every path out of the parent's wait).
class Child {
 public:
  explicit Child(pid_t pid) : pid_(pid) {}
  ~Child() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      Reap();
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  // The child's wait status.
  int Reap() {
    int status = 0;
    while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    pid_ = -1;
    return status;
  }

 private:
  pid_t pid_;
};

}  // namespace

std::string SignalName(int signal) {
  const char* abbrev = ::sigabbrev_np(signal);
  return abbrev != nullptr ? std::string("SIG") + abbrev : "signal " + std::to_string(signal);
}

std::string RunIsolated(const std::function<std::string()>& work, std::chrono::seconds limit,
                        size_t max_result_bytes) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    throw IsolatedFailure{IsolatedFailure::Kind::kNoProcess,
                          std::string("pipe: ") + std::strerror(errno), 0};
  }
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    throw IsolatedFailure{IsolatedFailure::Kind::kNoProcess,
                          std::string("fork: ") + std::strerror(err), 0};
  }
  if (pid == 0) {
    ::close(fds[0]);
    RunChild(work, fds[1]);
  }
  ::close(fds[1]);
  Child child(pid);
  std::string bytes;
  const auto deadline = std::chrono::steady_clock::now() + limit;
  bool too_long = false;
  char buffer[65536];
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      too_long = true;
      break;
    }
    pollfd p{fds[0], POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(std::min<long long>(left.count(), 1000)));
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) continue;
    const ssize_t n = ::read(fds[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // the child closed its end (finished or died)
    bytes.append(buffer, static_cast<size_t>(n));
    if (bytes.size() > max_result_bytes + 1) {
      ::close(fds[0]);
      throw IsolatedFailure{
          IsolatedFailure::Kind::kFailed,
          "the result is larger than " + std::to_string(max_result_bytes) + " bytes", 0};
    }
  }
  ::close(fds[0]);
  if (too_long) throw IsolatedFailure{IsolatedFailure::Kind::kTimedOut, "", 0};
  const int status = child.Reap();
  if (WIFSIGNALED(status)) {
    throw IsolatedFailure{IsolatedFailure::Kind::kCrashed, "", WTERMSIG(status)};
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || bytes.empty()) {
    throw IsolatedFailure{
        IsolatedFailure::Kind::kCrashed,
        "exit status " + std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1), 0};
  }
  const char tag = bytes[0];
  bytes.erase(0, 1);
  if (tag == kResult) return bytes;
  throw IsolatedFailure{
      tag == kRefused ? IsolatedFailure::Kind::kRefused : IsolatedFailure::Kind::kFailed, bytes, 0};
}

}  // namespace metabeam::io::internal
