#pragma once
/// @file
/// Writing output files so that nothing is ever left half-written.

#include <string>

namespace metabeam::io {

/// Writes `content` to `path` by writing a temporary file beside it (`path.tmp-<pid>`),
/// flushing it, and renaming it over `path`. On failure the temporary file is removed and
/// `path` keeps its previous content.
/// @throws std::invalid_argument naming the path if it cannot be created or replaced (missing
///         folder, no permission, a folder in the way); std::runtime_error if writing fails
///         midway (e.g. a full disk).
void WriteFileAtomically(const std::string& path, const std::string& content);

/// Reads a whole file. @throws std::invalid_argument naming the path if it cannot be read.
std::string ReadFile(const std::string& path);

}  // namespace metabeam::io
