#include "metabeam/io/atomic_file.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <system_error>

#include "metabeam/io/temporary_paths.h"

namespace metabeam::io {
namespace {

namespace fs = std::filesystem;

std::string OsError(int err) { return std::strerror(err); }

// What a write to a path does, once its symbolic links are followed.
enum class TargetKind {
  kNew,           // nothing there yet: created atomically
  kRegular,       // a regular file: replaced atomically
  kWriteThrough,  // a character device or a FIFO: opened and written, never replaced
};

struct Target {
  std::string path;  // the final target, links followed
  TargetKind kind = TargetKind::kNew;
  bool fifo = false;
};

// The folder of `path` ("." for a bare file name). A path rather than `string = "."`, whose
// inlined copy GCC 12 misreads as an overlapping memcpy (-Wrestrict).
std::string FolderOf(const std::string& path) {
  fs::path parent = fs::path(path).parent_path();
  if (parent.empty()) parent = fs::path(".");
  return parent.string();
}

// Refuses `path` (the name the user gave, `shown`) if it is the same file as an input.
void RefuseInputs(const struct stat& st, const std::string& shown,
                  const std::vector<std::string>& inputs) {
  for (const std::string& input : inputs) {
    struct stat in {};
    if (::stat(input.c_str(), &in) == 0 && in.st_dev == st.st_dev && in.st_ino == st.st_ino) {
      throw std::invalid_argument(fmt::format(
          "cannot write '{}': it is the same file as the input '{}'; choose another output.", shown,
          input));
    }
  }
  if (!InputProtection()) return;
  if (const std::optional<InputFile> in = FindInput(st.st_dev, st.st_ino)) {
    throw std::invalid_argument(fmt::format(
        "cannot write '{}': it is the same file as the input '{}'; choose another output.", shown,
        in->path));
  }
}

// Refuses a new file `path` whose canonical path is that of an input.
void RefuseInputsByName(const std::string& path, const std::string& shown,
                        const std::vector<std::string>& inputs) {
  if (inputs.empty()) return;
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(path, ec);
  if (ec) return;
  for (const std::string& input : inputs) {
    const fs::path other = fs::weakly_canonical(input, ec);
    if (!ec && other == canonical) {
      throw std::invalid_argument(fmt::format(
          "cannot write '{}': it is the same file as the input '{}'; choose another output.", shown,
          input));
    }
  }
}

// Checks that this process may create files in the folder of `path`.
void RequireWritableFolder(const std::string& path, const std::string& shown) {
  const std::string folder = FolderOf(path);
  struct stat st {};
  if (::stat(folder.c_str(), &st) != 0) {
    const int err = errno;
    if (err == ENOENT) {
      throw std::invalid_argument(fmt::format(
          "cannot write '{}': the folder '{}' does not exist ({}).", shown, folder, OsError(err)));
    }
    throw std::invalid_argument(fmt::format("cannot write '{}': {}.", shown, OsError(err)));
  }
  if (!S_ISDIR(st.st_mode)) {
    throw std::invalid_argument(fmt::format("cannot write '{}': '{}' is {}, not a folder.", shown,
                                            folder, DescribeFileKind(st.st_mode)));
  }
  if (::access(folder.c_str(), W_OK | X_OK) != 0) {
    throw std::invalid_argument(fmt::format("cannot write '{}': cannot create files in '{}': {}.",
                                            shown, folder, OsError(errno)));
  }
}

// What writing `path` would do; refuses what may not be written (see the header's table).
Target ResolveTarget(const std::string& path, const std::vector<std::string>& inputs) {
  Target t;
  t.path = path;
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) {
    const int err = errno;
    if (err != ENOENT)
      throw std::invalid_argument(fmt::format("cannot write '{}': {}.", path, OsError(err)));
    RequireWritableFolder(path, path);
    RefuseInputsByName(path, path, inputs);
    t.kind = TargetKind::kNew;
    return t;
  }
  if (S_ISLNK(st.st_mode)) {
    // Follow the link deliberately: the target is written, the link stays a link.
    std::error_code ec;
    const fs::path final_target = fs::canonical(path, ec);
    if (ec) {
      std::error_code ignored;
      const fs::path to = fs::read_symlink(path, ignored);
      throw std::invalid_argument(fmt::format(
          "cannot write '{}': it is a symbolic link to '{}', which does not exist ({}); "
          "metabeam does not create the target of a dangling link.",
          path, to.string(), ec.message()));
    }
    t.path = final_target.string();
    if (::stat(t.path.c_str(), &st) != 0) {
      throw std::invalid_argument(fmt::format("cannot write '{}': {}.", path, OsError(errno)));
    }
  }
  // Messages name the path as the user gave it.
  const std::string& shown = path;
  if (S_ISREG(st.st_mode)) {
    RefuseInputs(st, shown, inputs);
    RequireWritableFolder(t.path, shown);
    t.kind = TargetKind::kRegular;
    return t;
  }
  if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode)) {
    RefuseInputs(st, shown, inputs);
    if (::access(t.path.c_str(), W_OK) != 0) {
      throw std::invalid_argument(fmt::format("cannot write '{}': {}.", shown, OsError(errno)));
    }
    t.kind = TargetKind::kWriteThrough;
    t.fifo = S_ISFIFO(st.st_mode);
    return t;
  }
  throw std::invalid_argument(
      fmt::format("cannot write '{}': it is {}{}; metabeam writes only regular files, character "
                  "devices and FIFOs.",
                  shown, DescribeFileKind(st.st_mode),
                  S_ISDIR(st.st_mode) ? " (" + OsError(EISDIR) + ")" : std::string()));
}

// Writes all of `content` to `fd`, retrying after signals and short writes; 0 or an errno.
// SIGPIPE is held for the calling thread, so that a FIFO whose reader left gives EPIPE instead
// of ending the process.
int WriteAll(int fd, const char* p, size_t left) {
  sigset_t pipe_only, previous;
  sigemptyset(&pipe_only);
  sigaddset(&pipe_only, SIGPIPE);
  pthread_sigmask(SIG_BLOCK, &pipe_only, &previous);
  int result = 0;
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      result = errno;
      break;
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
  if (result == EPIPE) {
    // Take the pending SIGPIPE before unblocking it.
    const struct timespec no_wait {};
    sigtimedwait(&pipe_only, nullptr, &no_wait);
  }
  pthread_sigmask(SIG_SETMASK, &previous, nullptr);
  return result;
}

// fsync, retried after signals; 0 or an errno.
int Sync(int fd) {
  while (::fsync(fd) != 0) {
    if (errno != EINTR) return errno;
  }
  return 0;
}

// Syncs the folder of `path` so that a rename into it is on disk.
void SyncFolderOf(const std::string& path, const std::string& shown) {
  const std::string folder = FolderOf(path);
  const int dir = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir < 0) {
    throw std::runtime_error(
        fmt::format("cannot write '{}': opening its folder '{}' to sync it failed: {}.", shown,
                    folder, OsError(errno)));
  }
  const int err = Sync(dir);
  ::close(dir);
  // Some file systems cannot sync a folder (EINVAL); the rename is then as durable as they
  // make it.
  if (err != 0 && err != EINVAL) {
    throw std::runtime_error(fmt::format("cannot write '{}': syncing its folder '{}' failed: {}.",
                                         shown, folder, OsError(err)));
  }
}

// Renames `tmp` over `target` and syncs the folder; `tmp` is already on disk.
void RenameAndSyncFolder(const std::string& tmp, const std::string& target,
                         const std::string& shown) {
  if (std::rename(tmp.c_str(), target.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw std::invalid_argument(fmt::format("cannot write '{}': {}.", shown, OsError(err)));
  }
  SyncFolderOf(target, shown);
}

// Opens a character device or FIFO for writing through it. A FIFO is opened without blocking
// first: with no reader that fails at once (ENXIO) instead of waiting for ever.
int OpenWriteThrough(const Target& t, const std::string& shown) {
  const int fd = ::open(t.path.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
  if (fd < 0) {
    if (t.fifo && errno == ENXIO) {
      throw std::invalid_argument(fmt::format(
          "cannot write '{}': it is a FIFO (named pipe) and no process is reading it.", shown));
    }
    throw std::invalid_argument(fmt::format("cannot write '{}': {}.", shown, OsError(errno)));
  }
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags < 0 || ::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK) != 0) {
    const int err = errno;
    ::close(fd);
    throw std::runtime_error(fmt::format("cannot write '{}': {}.", shown, OsError(err)));
  }
  return fd;
}

void WriteThrough(const Target& t, const std::string& shown, const std::string& content) {
  const int fd = OpenWriteThrough(t, shown);
  int err = WriteAll(fd, content.data(), content.size());
  if (::close(fd) != 0 && err == 0) err = errno;
  if (err != 0)
    throw std::runtime_error(fmt::format("cannot write '{}': {}.", shown, OsError(err)));
}

// The bytes of a temporary file this process wrote (no cap: it is ours).
std::string ReadOwnFile(const std::string& path, const std::string& shown) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    throw std::runtime_error(
        fmt::format("cannot write '{}': reopening '{}' failed: {}.", shown, path, OsError(errno)));
  }
  std::string content;
  char buffer[1 << 16];
  while (true) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      throw std::runtime_error(
          fmt::format("cannot write '{}': reading '{}' failed: {}.", shown, path, OsError(err)));
    }
    if (n == 0) break;
    content.append(buffer, static_cast<size_t>(n));
  }
  ::close(fd);
  return content;
}

// Syncs the complete temporary `tmp` and renames it over the regular or new target.
void CommitRegular(const std::string& tmp, const Target& t, const std::string& shown) {
  const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw std::runtime_error(fmt::format("cannot write '{}': reopening '{}' to sync it failed: {}.",
                                         shown, tmp, OsError(err)));
  }
  int err = Sync(fd);
  if (::close(fd) != 0 && err == 0) err = errno;
  if (err != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error(
        fmt::format("cannot write '{}': syncing '{}' failed: {}.", shown, tmp, OsError(err)));
  }
  RenameAndSyncFolder(tmp, t.path, shown);
}

// A temporary file outside the target's folder, for what is written through a device or FIFO.
std::string ScratchPath() {
  static std::atomic<int> counter{0};
  return (fs::temp_directory_path() /
          fmt::format("metabeam-{}-{}.tmp", ::getpid(), counter.fetch_add(1)))
      .string();
}

}  // namespace

void CheckOutputPath(const std::string& path, const std::vector<std::string>& inputs) {
  ResolveTarget(path, inputs);
}

void CheckOutputFolder(const std::string& dir, const std::vector<std::string>& files,
                       const std::vector<std::string>& inputs) {
  std::error_code ec;
  fs::path existing = fs::absolute(dir, ec).lexically_normal();
  if (existing.has_filename() == false && existing.has_parent_path())
    existing = existing.parent_path();
  const bool exists = fs::exists(existing, ec);
  while (!fs::exists(existing, ec) && existing.has_parent_path() &&
         existing.parent_path() != existing)
    existing = existing.parent_path();
  struct stat st {};
  if (::stat(existing.c_str(), &st) != 0) {
    throw std::invalid_argument(fmt::format("cannot write into '{}': {}.", dir, OsError(errno)));
  }
  if (!S_ISDIR(st.st_mode)) {
    throw std::invalid_argument(fmt::format("cannot write into '{}': '{}' is {}, not a folder.",
                                            dir, existing.string(), DescribeFileKind(st.st_mode)));
  }
  if (::access(existing.c_str(), W_OK | X_OK) != 0) {
    throw std::invalid_argument(
        fmt::format("cannot write into '{}': cannot create files in '{}': {}.", dir,
                    existing.string(), OsError(errno)));
  }
  if (!exists) return;
  for (const std::string& name : files) CheckOutputPath((fs::path(dir) / name).string(), inputs);
}

std::string TemporaryPathFor(const std::string& path) {
  return fmt::format("{}.tmp-{}", path, ::getpid());
}

void WriteFileAtomically(const std::string& path, const std::string& content) {
  const Target t = ResolveTarget(path, {});
  if (t.kind == TargetKind::kWriteThrough) {
    WriteThrough(t, path, content);
    return;
  }
  const std::string tmp = TemporaryPathFor(t.path);
  const TemporaryPathGuard guard(tmp);
  // O_NOFOLLOW: a symbolic link planted at the temporary name is not followed.
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0666);
  if (fd < 0) {
    // The path itself is wrong (no permission, a folder in the way): bad input.
    throw std::invalid_argument(fmt::format("cannot write '{}': {}.", path, OsError(errno)));
  }
  int err = WriteAll(fd, content.data(), content.size());
  if (err == 0) err = Sync(fd);
  if (::close(fd) != 0 && err == 0) err = errno;
  if (err != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error(fmt::format("cannot write '{}': {}.", path, OsError(err)));
  }
  RenameAndSyncFolder(tmp, t.path, path);
}

namespace {

// Completes a write whose content is complete in `tmp`: a write-through target (a device, a
// FIFO) receives the content and `tmp` is removed; a regular target is replaced by `tmp`.
void Finish(const std::string& tmp, const Target& t, const std::string& path) {
  if (t.kind == TargetKind::kWriteThrough) {
    std::string content;
    try {
      content = ReadOwnFile(tmp, path);
    } catch (...) {
      std::remove(tmp.c_str());
      throw;
    }
    std::remove(tmp.c_str());
    WriteThrough(t, path, content);
    return;
  }
  CommitRegular(tmp, t, path);
}

}  // namespace

void WriteFileWith(const std::string& path, const std::function<void(const std::string&)>& write) {
  const Target t = ResolveTarget(path, {});
  const std::string tmp =
      t.kind == TargetKind::kWriteThrough ? ScratchPath() : TemporaryPathFor(t.path);
  const TemporaryPathGuard guard(tmp);
  try {
    write(tmp);
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  Finish(tmp, t, path);
}

void CommitAtomically(const std::string& tmp, const std::string& target) {
  Target t;
  try {
    t = ResolveTarget(target, {});
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  Finish(tmp, t, target);
}

}  // namespace metabeam::io
