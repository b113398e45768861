#pragma once
/// @file
/// The temporary files and folders of unfinished writes, and their removal when the program is
/// interrupted. The atomic writers (atomic_file.h) and the report register each temporary
/// path for as long as it exists; InstallInterruptCleanup makes SIGINT and SIGTERM remove
/// every registered path before the process ends, so that an interrupted run leaves no
/// `*.tmp-<pid>` behind.

#include <string>

namespace metabeam::io {

/// Registers `path` (a file or a folder) as the temporary of a write in progress, removed if
/// the process is interrupted. Registering a path twice keeps one entry.
void RegisterTemporaryPath(const std::string& path);

/// Unregisters `path`, once it has been renamed into place or removed.
void UnregisterTemporaryPath(const std::string& path);

/// Registers a temporary path for the lifetime of the guard (RAII); release() once the path has
/// been renamed into place, else the destructor only unregisters it (it does not remove it).
class TemporaryPathGuard {
 public:
  explicit TemporaryPathGuard(std::string path);
  ~TemporaryPathGuard();
  TemporaryPathGuard(const TemporaryPathGuard&) = delete;
  TemporaryPathGuard& operator=(const TemporaryPathGuard&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// Installs the interrupt cleanup, once per process, best before any other thread starts:
/// SIGINT and SIGTERM are caught by a handler that wakes a watcher thread and holds the
/// interrupted thread for up to ten seconds (so that it writes nothing more); the watcher removes
/// every registered temporary path (under the registry's lock, so that no write registers or
/// renames meanwhile), prints one line on stderr, e.g. "metabeam: interrupted (SIGINT); removed
/// the unfinished rep.tmp-123/", and ends the process with the shell's code for the signal,
/// 128 + its number: 130 for SIGINT, 143 for SIGTERM. A handler rather than a signal mask
/// because libraries may start threads of their own (a BLAS pool) that do not block signals.
/// `program` names the program in the line. Calling it again does nothing.
void InstallInterruptCleanup(const std::string& program = "metabeam");

}  // namespace metabeam::io
