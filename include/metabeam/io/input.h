#pragma once
/// @file
/// Reading input files safely: one function, ReadFile, reads every file metabeam takes as
/// input (projects, plant files, measured FRFs). It reads only regular files, so that a FIFO,
/// a device such as `/dev/zero` or a folder named as an input is refused with a message
/// instead of blocking or reading forever, and it caps the size of what it reads.
///
/// Every file read is also recorded by device and inode in a process-wide list of inputs; when
/// input protection is on (SetInputProtection, which the `metabeam` program turns on), the
/// output layer (atomic_file.h) refuses to replace any of them, so that no command can
/// overwrite a file it read, whether or not the command named that file.

#include <sys/types.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace metabeam::io {

/// The largest project file (TOML) and plant file (JSON) read: 64 MiB. Real ones are a few
/// kilobytes (a plant of a few hundred states is about a megabyte).
inline constexpr std::uint64_t kMaxProjectFileBytes = std::uint64_t{64} << 20;
/// The largest plant file read (metabeam.statespace/1 JSON): 64 MiB, as for projects.
inline constexpr std::uint64_t kMaxPlantFileBytes = std::uint64_t{64} << 20;
/// The largest measured-FRF file read (UFF58, MAT, CSV): 1 GiB, room for hundreds of channels
/// at hundreds of thousands of frequencies.
inline constexpr std::uint64_t kMaxFrfFileBytes = std::uint64_t{1} << 30;

/// "a regular file", "a folder", "a FIFO", "a character device", "a block device",
/// "a socket", "a symbolic link" or "an unknown kind of file", for a `st_mode`.
std::string DescribeFileKind(mode_t mode);

/// Checks that `path` names a regular file of at most `max_bytes` bytes that this process can
/// read, without reading it (for a library that reads by path itself, such as matio), and
/// records it as an input. @throws std::invalid_argument as ReadFile.
void CheckInputFile(const std::string& path, std::uint64_t max_bytes);

/// Reads the whole of the regular file `path`, of at most `max_bytes` bytes, and records it as
/// an input. The file is opened without blocking (a FIFO never waits for a writer), its kind
/// and size are taken from the open descriptor (fstat), and reading stops at `max_bytes` + 1
/// bytes in case the file grows while it is read.
/// @throws std::invalid_argument naming the path if it cannot be opened or read, if it is not
///         a regular file (naming what it is: a FIFO, a device, a folder…), or if it is larger
///         than `max_bytes` (naming its size and the cap).
std::string ReadFile(const std::string& path, std::uint64_t max_bytes = kMaxProjectFileBytes);

/// A file this process has read (ReadFile, CheckInputFile).
struct InputFile {
  dev_t device = 0;
  ino_t inode = 0;
  std::string path;  ///< as it was given to the reader
};

/// The input with this device and inode, if this process has read it.
std::optional<InputFile> FindInput(dev_t device, ino_t inode);

/// Every input this process has read, in the order first read.
std::vector<InputFile> Inputs();

/// Turns the refusal to overwrite inputs on or off (it starts off, so that a program may
/// rewrite a file it read, as the library's own round-trip tests do); returns the previous
/// setting. The `metabeam` program turns it on.
bool SetInputProtection(bool on);

/// Whether the output layer refuses to replace inputs (SetInputProtection).
bool InputProtection();

}  // namespace metabeam::io
