#pragma once
// Running a parse in a child process, so that a library that is not safe on corrupted input
// (HDF5, which matio reads MAT v7.3 files with) cannot crash, corrupt or hang metabeam.

#include <chrono>
#include <functional>
#include <string>

namespace metabeam::io::internal {

// How a child's work ended, when it did not return a result.
struct IsolatedFailure {
  enum class Kind {
    kRefused,    // the work threw std::invalid_argument; `message` is its text
    kFailed,     // the work threw another exception; `message` is its text
    kCrashed,    // the child was killed by signal `signal` (a crash, or the kernel's OOM killer)
    kTimedOut,   // the child did not finish within the time limit and was killed
    kNoProcess,  // no child could be started; `message` says why
  };
  Kind kind = Kind::kFailed;
  std::string message;
  int signal = 0;
};

// Runs `work` in a forked child and returns the bytes it returned. The child has the default
// SIGINT/SIGTERM actions, writes its result into a pipe and leaves with _exit (no atexit
// handlers, no flush of the parent's buffers). At most `max_result_bytes` are accepted.
// @throws IsolatedFailure if the work threw, the child died or it ran longer than `limit`.
std::string RunIsolated(const std::function<std::string()>& work, std::chrono::seconds limit,
                        size_t max_result_bytes);

// The name of a signal for messages ("SIGSEGV").
std::string SignalName(int signal);

}  // namespace metabeam::io::internal
