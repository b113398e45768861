#pragma once
/// @file
/// The output layer: every file metabeam writes goes through WriteFileAtomically, or, for a
/// library that writes by path itself (matio), through WriteFileWith. Commands check their
/// output paths up front with CheckOutputPath and CheckOutputFolder, before any work.
///
/// What a write does depends on what the path names (symbolic links are followed to their
/// final target, so that the link stays a link and its target is written):
///
/// | the path names            | the write                                                   |
/// |---------------------------|-------------------------------------------------------------|
/// | nothing (a new file)      | created atomically, as below                                |
/// | a regular file            | replaced atomically, as below; refused if it is an input    |
/// | a character device        | written through (`/dev/null`, a terminal); never replaced   |
/// | a FIFO                    | written through; refused if no process reads it             |
/// | a dangling symbolic link  | refused                                                     |
/// | a folder, socket, block device | refused                                                |
///
/// The atomic sequence: the content goes to a temporary file beside the target
/// (`target.tmp-<pid>`, in the same folder so that the rename cannot cross file systems),
/// registered for removal on an interrupt (temporary_paths.h), which is flushed and `fsync`ed;
/// it is then renamed over the target, which POSIX makes atomic, and the folder is `fsync`ed so
/// that the rename itself is on disk. A reader sees either the old file or the new one, never a
/// mixture, and on any failure the temporary file is removed and the target keeps its previous
/// content.
///
/// An output is refused when it is the same file (device and inode, through symbolic and hard
/// links) as an input named to the check, or, with input protection on (input.h), as any file
/// this process has read.

#include <functional>
#include <string>
#include <vector>

#include "metabeam/io/input.h"

namespace metabeam::io {

/// Checks, without writing, that `path` can be written by WriteFileAtomically: its folder
/// exists and this process may create files in it, it is not a folder, socket, block device or
/// dangling symbolic link, and it is not the same file as any of `inputs` (nor, with input
/// protection on, as a file already read). A path that does not exist yet is compared with
/// the inputs by its canonical path. A FIFO passes; whether a process reads it is known only
/// when it is written.
/// @throws std::invalid_argument naming the path (and the input it would overwrite).
void CheckOutputPath(const std::string& path, const std::vector<std::string>& inputs = {});

/// Checks, without writing, that the folder `dir` exists and is writable or can be created (its
/// nearest existing ancestor is a writable folder), and, if it exists, that each of `files`
/// inside it passes CheckOutputPath against `inputs`.
/// @throws std::invalid_argument naming the path.
void CheckOutputFolder(const std::string& dir, const std::vector<std::string>& files = {},
                       const std::vector<std::string>& inputs = {});

/// Writes `content` to `path` (see the file comment).
/// @throws std::invalid_argument naming the path and the reason if it cannot be created or
///         replaced (missing folder, no permission, a folder in the way, an input, a FIFO
///         without a reader); std::runtime_error naming the path and the OS error if writing
///         or syncing fails midway (e.g. a full disk).
void WriteFileAtomically(const std::string& path, const std::string& content);

/// Writes `path` through `write`, which creates the complete file at the path it is given (a
/// registered temporary beside the target, or, for a device or FIFO, one in the system's
/// temporary folder whose bytes are then written through); then commits it as
/// WriteFileAtomically does. If `write` throws, the temporary is removed and the exception
/// propagates. @throws as WriteFileAtomically.
void WriteFileWith(const std::string& path, const std::function<void(const std::string&)>& write);

/// The temporary name beside `path` that WriteFileAtomically uses, `path.tmp-<pid>`.
std::string TemporaryPathFor(const std::string& path);

/// Finishes a write whose content is complete in the file `tmp`: for a regular or new `target`,
/// `fsync`s `tmp`, renames it over `target` and `fsync`s the folder (so `tmp` must be in the
/// target's folder); for a device or FIFO, writes the bytes of `tmp` through and removes it.
/// On failure `tmp` is removed and `target` is left as it was.
/// @throws std::invalid_argument naming `target` if it may not be written (see
///         CheckOutputPath) or the rename fails (e.g. a folder in the way);
///         std::runtime_error naming the path and the OS error if a sync fails.
void CommitAtomically(const std::string& tmp, const std::string& target);

}  // namespace metabeam::io
