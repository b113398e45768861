#pragma once
/// @file
/// Writing output files so that nothing is ever left half-written, even across a crash or a
/// power cut: every file metabeam writes goes through WriteFileAtomically, or, for a library
/// that writes by path itself (matio), through TemporaryPathFor and CommitAtomically.
///
/// The sequence: the content goes to a temporary file beside the target (`path.tmp-<pid>`, in
/// the same folder so that the rename cannot cross file systems), which is flushed and
/// `fsync`ed; it is then renamed over the target, which POSIX makes atomic, and the folder is
/// `fsync`ed so that the rename itself is on disk. A reader sees either the old file or the new
/// one, never a mixture, and on any failure the temporary file is removed and the target keeps
/// its previous content.

#include <string>

namespace metabeam::io {

/// Writes `content` to `path` atomically (see the file comment).
/// @throws std::invalid_argument naming the path and the OS error if it cannot be created or
///         replaced (missing folder, no permission, a folder in the way); std::runtime_error
///         naming the path and the OS error if writing or syncing fails midway (e.g. a full
///         disk).
void WriteFileAtomically(const std::string& path, const std::string& content);

/// The temporary name beside `path` that WriteFileAtomically uses, `path.tmp-<pid>`, for a
/// writer that must create the file itself; hand it to CommitAtomically when it is complete.
std::string TemporaryPathFor(const std::string& path);

/// Finishes an atomic write whose content is complete in the file `tmp` (in the same folder as
/// `target`): `fsync`s it, renames it over `target` and `fsync`s the folder. On failure `tmp`
/// is removed and `target` is left as it was.
/// @throws std::invalid_argument naming `target` and the OS error if the rename fails (e.g. a
///         folder in the way); std::runtime_error naming the path and the OS error if a sync
///         fails.
void CommitAtomically(const std::string& tmp, const std::string& target);

/// Reads a whole file. @throws std::invalid_argument naming the path if it cannot be read.
std::string ReadFile(const std::string& path);

}  // namespace metabeam::io
