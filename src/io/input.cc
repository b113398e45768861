#include "metabeam/io/input.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <stdexcept>

namespace metabeam::io {
namespace {

std::mutex& InputsMutex() {
  static std::mutex m;
  return m;
}

std::vector<InputFile>& InputList() {
  static std::vector<InputFile> list;
  return list;
}

std::atomic<bool> protect_inputs{false};

void Record(const struct stat& st, const std::string& path) {
  const std::lock_guard<std::mutex> lock(InputsMutex());
  // A file read again (or an inode reused after a deletion) keeps one entry, with the latest
  // name.
  for (InputFile& f : InputList()) {
    if (f.device == st.st_dev && f.inode == st.st_ino) {
      f.path = path;
      return;
    }
  }
  InputList().push_back({st.st_dev, st.st_ino, path});
}

std::string Mib(std::uint64_t bytes) {
  return fmt::format("{:.4g} MiB", static_cast<double>(bytes) / (1 << 20));
}

[[noreturn]] void TooLarge(const std::string& path, std::uint64_t bytes, std::uint64_t max_bytes) {
  throw std::invalid_argument(
      fmt::format("cannot read '{}': it is {} bytes ({}), more than the {}-byte ({}) limit for "
                  "this kind of input file.",
                  path, bytes, Mib(bytes), max_bytes, Mib(max_bytes)));
}

// Opens `path` for reading without blocking on a FIFO, checks that it is a regular file of at
// most `max_bytes`, records it, and returns the descriptor (blocking again) and its size.
int OpenInput(const std::string& path, std::uint64_t max_bytes, std::uint64_t* size) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (fd < 0) {
    throw std::invalid_argument(fmt::format("cannot open '{}': {}.", path, std::strerror(errno)));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    ::close(fd);
    throw std::invalid_argument(fmt::format("cannot read '{}': {}.", path, std::strerror(err)));
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    throw std::invalid_argument(fmt::format(
        "cannot read '{}': it is {}, not a regular file; metabeam reads its inputs only from "
        "regular files.",
        path, DescribeFileKind(st.st_mode)));
  }
  const auto bytes = static_cast<std::uint64_t>(st.st_size);
  if (bytes > max_bytes) {
    ::close(fd);
    TooLarge(path, bytes, max_bytes);
  }
  // A regular file never blocks; clearing the flag keeps reads plain.
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags >= 0) ::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK);
  Record(st, path);
  *size = bytes;
  return fd;
}

}  // namespace

std::string DescribeFileKind(mode_t mode) {
  if (S_ISREG(mode)) return "a regular file";
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISLNK(mode)) return "a symbolic link";
  return "an unknown kind of file";
}

void CheckInputFile(const std::string& path, std::uint64_t max_bytes) {
  std::uint64_t size = 0;
  ::close(OpenInput(path, max_bytes, &size));
}

std::string ReadFile(const std::string& path, std::uint64_t max_bytes) {
  std::uint64_t size = 0;
  const int fd = OpenInput(path, max_bytes, &size);
  std::string content;
  content.reserve(size);
  // Read up to one byte past the cap: a file that grows while it is read is caught too.
  char buffer[1 << 16];
  while (content.size() <= max_bytes) {
    const std::uint64_t want =
        std::min<std::uint64_t>(sizeof buffer, max_bytes + 1 - content.size());
    const ssize_t n = ::read(fd, buffer, want);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      throw std::invalid_argument(fmt::format("cannot read '{}': {}.", path, std::strerror(err)));
    }
    if (n == 0) break;
    content.append(buffer, static_cast<size_t>(n));
  }
  ::close(fd);
  if (content.size() > max_bytes) {
    throw std::invalid_argument(
        fmt::format("cannot read '{}': it grew past the {}-byte ({}) limit for this kind of "
                    "input file while it was read.",
                    path, max_bytes, Mib(max_bytes)));
  }
  return content;
}

std::optional<InputFile> FindInput(dev_t device, ino_t inode) {
  const std::lock_guard<std::mutex> lock(InputsMutex());
  for (const InputFile& f : InputList())
    if (f.device == device && f.inode == inode) return f;
  return std::nullopt;
}

std::vector<InputFile> Inputs() {
  const std::lock_guard<std::mutex> lock(InputsMutex());
  return InputList();
}

bool SetInputProtection(bool on) { return protect_inputs.exchange(on); }

bool InputProtection() { return protect_inputs.load(); }

}  // namespace metabeam::io
