#include "metabeam/io/temporary_paths.h"

#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

#include "io/internal/write_all.h"

namespace metabeam::io {
namespace {

std::mutex& RegistryMutex() {
  static std::mutex m;
  return m;
}

std::vector<std::string>& Registry() {
  static std::vector<std::string> paths;
  return paths;
}

// The pipe the signal handler writes the signal number to; the watcher thread reads it.
int wake_pipe[2] = {-1, -1};

// How long the handler holds the interrupted thread; the watcher ends the process well before,
// and if it ever waits on a lock the held thread owns (a lock of malloc), the thread goes on
// after this and releases it.
constexpr unsigned kHoldSeconds = 10;

// Wakes the watcher, then holds the interrupted thread here: it does no more work (writes no
// more files) while the watcher cleans up and ends the process. The watcher itself never runs
// this (it blocks the signals). Only async-signal-safe calls.
extern "C" void OnInterrupt(int sig) {
  const unsigned char byte = static_cast<unsigned char>(sig);
  if (::write(wake_pipe[1], &byte, 1) != 1) {
    // No watcher to wake: end as the signal would have without the handler.
    ::signal(sig, SIG_DFL);
    ::raise(sig);
    return;
  }
  for (unsigned k = 0; k < kHoldSeconds; ++k) ::sleep(1);
}

void WriteAllToStderr(const std::string& text) {
  internal::WriteAll(STDERR_FILENO, text.data(), text.size());
}

void Watch(std::string program) {
  unsigned char byte = 0;
  while (true) {
    const ssize_t n = ::read(wake_pipe[0], &byte, 1);
    if (n == 1) break;
    if (n < 0 && errno == EINTR) continue;
    return;  // the pipe is gone: nothing to watch
  }
  const int sig = byte;
  // Held until _exit: no write registers, renames or unregisters a path meanwhile.
  RegistryMutex().lock();
  std::vector<std::string> removed;
  for (const std::string& path : Registry()) {
    std::error_code ec;
    const std::filesystem::file_status status = std::filesystem::symlink_status(path, ec);
    if (!std::filesystem::exists(status)) continue;
    const bool folder = std::filesystem::is_directory(status);
    // A writer may still be adding files to a folder being removed: try a few times.
    for (int attempt = 0; attempt < 5; ++attempt) {
      std::filesystem::remove_all(path, ec);
      if (!std::filesystem::exists(std::filesystem::symlink_status(path, ec))) break;
    }
    removed.push_back(std::filesystem::path(path).filename().string() + (folder ? "/" : ""));
  }
  std::string line = program + ": interrupted (" + (sig == SIGINT ? "SIGINT" : "SIGTERM") + ")";
  if (!removed.empty()) {
    line += "; removed the unfinished ";
    for (size_t k = 0; k < removed.size(); ++k) line += (k ? ", " : "") + removed[k];
  }
  line += "\n";
  WriteAllToStderr(line);
  ::_exit(128 + sig);
}

// Holds the registry's lock with SIGINT and SIGTERM blocked in this thread: the handler, which
// never returns, must not run on a thread that holds the lock the watcher needs.
class RegistryLock {
 public:
  RegistryLock() {
    sigset_t interrupts;
    sigemptyset(&interrupts);
    sigaddset(&interrupts, SIGINT);
    sigaddset(&interrupts, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &interrupts, &previous_);
    RegistryMutex().lock();
  }
  ~RegistryLock() {
    RegistryMutex().unlock();
    pthread_sigmask(SIG_SETMASK, &previous_, nullptr);
  }
  RegistryLock(const RegistryLock&) = delete;
  RegistryLock& operator=(const RegistryLock&) = delete;

 private:
  sigset_t previous_;
};

}  // namespace

void RegisterTemporaryPath(const std::string& path) {
  const RegistryLock lock;
  auto& paths = Registry();
  if (std::find(paths.begin(), paths.end(), path) == paths.end()) paths.push_back(path);
}

void UnregisterTemporaryPath(const std::string& path) {
  const RegistryLock lock;
  auto& paths = Registry();
  paths.erase(std::remove(paths.begin(), paths.end(), path), paths.end());
}

TemporaryPathGuard::TemporaryPathGuard(std::string path) : path_(std::move(path)) {
  RegisterTemporaryPath(path_);
}

TemporaryPathGuard::~TemporaryPathGuard() { UnregisterTemporaryPath(path_); }

void InstallInterruptCleanup(const std::string& program) {
  static std::once_flag once;
  std::call_once(once, [&] {
    if (::pipe2(wake_pipe, O_CLOEXEC) != 0) return;
    // The watcher starts with SIGINT and SIGTERM blocked (a thread inherits its creator's mask),
    // so that the handler never runs on it.
    sigset_t interrupts, previous;
    sigemptyset(&interrupts);
    sigaddset(&interrupts, SIGINT);
    sigaddset(&interrupts, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &interrupts, &previous);
    std::thread(Watch, program).detach();
    pthread_sigmask(SIG_SETMASK, &previous, nullptr);
    struct sigaction action {};
    action.sa_handler = OnInterrupt;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESTART;
    ::sigaction(SIGINT, &action, nullptr);
    ::sigaction(SIGTERM, &action, nullptr);
  });
}

}  // namespace metabeam::io
