#include "metabeam/io/atomic_file.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace metabeam::io {
namespace {

std::string OsError(int err) { return std::strerror(err); }

// Writes all of `content` to `fd`, retrying after signals and short writes; 0 or an errno.
int WriteAll(int fd, const std::string& content) {
  const char* p = content.data();
  size_t left = content.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
  return 0;
}

// fsync, retried after signals; 0 or an errno.
int Sync(int fd) {
  while (::fsync(fd) != 0) {
    if (errno != EINTR) return errno;
  }
  return 0;
}

// Renames `tmp` over `target` and syncs the folder; `tmp` is already on disk.
void RenameAndSyncFolder(const std::string& tmp, const std::string& target) {
  if (std::rename(tmp.c_str(), target.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw std::invalid_argument(fmt::format("cannot write '{}': {}.", target, OsError(err)));
  }
  // The folder to sync ("." for a bare file name). A path rather than `string = "."`, whose
  // inlined copy GCC 12 misreads as an overlapping memcpy (-Wrestrict).
  std::filesystem::path parent = std::filesystem::path(target).parent_path();
  if (parent.empty()) parent = std::filesystem::path(".");
  const std::string folder = parent.string();
  const int dir = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir < 0) {
    throw std::runtime_error(
        fmt::format("cannot write '{}': opening its folder '{}' to sync it "
                    "failed: {}.",
                    target, folder, OsError(errno)));
  }
  const int err = Sync(dir);
  ::close(dir);
  // Some file systems cannot sync a folder (EINVAL); the rename is then as durable as they
  // make it.
  if (err != 0 && err != EINVAL) {
    throw std::runtime_error(fmt::format("cannot write '{}': syncing its folder '{}' failed: {}.",
                                         target, folder, OsError(err)));
  }
}

}  // namespace

std::string TemporaryPathFor(const std::string& path) {
  return fmt::format("{}.tmp-{}", path, ::getpid());
}

void WriteFileAtomically(const std::string& path, const std::string& content) {
  const std::string tmp = TemporaryPathFor(path);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) {
    // The path itself is wrong (missing folder, no permission): bad input.
    throw std::invalid_argument(fmt::format("cannot write '{}': {}.", path, OsError(errno)));
  }
  int err = WriteAll(fd, content);
  if (err == 0) err = Sync(fd);
  if (::close(fd) != 0 && err == 0) err = errno;
  if (err != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error(fmt::format("cannot write '{}': {}.", path, OsError(err)));
  }
  RenameAndSyncFolder(tmp, path);
}

void CommitAtomically(const std::string& tmp, const std::string& target) {
  const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw std::runtime_error(fmt::format("cannot write '{}': reopening '{}' to sync it failed: {}.",
                                         target, tmp, OsError(err)));
  }
  int err = Sync(fd);
  if (::close(fd) != 0 && err == 0) err = errno;
  if (err != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error(
        fmt::format("cannot write '{}': syncing '{}' failed: {}.", target, tmp, OsError(err)));
  }
  RenameAndSyncFolder(tmp, target);
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw std::invalid_argument(fmt::format("cannot read '{}': {}.", path, std::strerror(errno)));
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace metabeam::io
