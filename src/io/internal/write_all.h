#pragma once
// Writing a whole buffer to a file descriptor with write(2), retrying after EINTR and partial
// writes. Async-signal-safe (no allocation), so the interrupt watcher may use it too.

#include <unistd.h>

#include <cerrno>
#include <cstddef>

namespace metabeam::io::internal {

// Writes `size` bytes from `data` to `fd`; stops silently at the first error other than EINTR
// (the callers have no better place to report it).
inline void WriteAll(int fd, const char* data, size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;
    data += n;
    size -= static_cast<size_t>(n);
  }
}

}  // namespace metabeam::io::internal
