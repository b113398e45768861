#pragma once
// The MAT header and, for v5, the element structure, checked before matio parses anything.
//
// matio trusts the sizes and dimensions it reads: a flipped byte in a tag or a dimension makes it
// allocate gigabytes (or, from an underflowed size, calloc 2^64 − x bytes) and recurse into
// garbage; under AddressSanitizer these allocations abort the process. Walking every tag of the
// file first, against the bytes that actually remain, turns these cases into one clear message.
// Compressed (miCOMPRESSED) variables are decompressed here with zlib (which matio links; Debian's
// matio.pc lists -lz) and their content walked the same way, so a stream that zlib refuses or
// whose content is inconsistent never reaches matio either.

#include <cstddef>
#include <string>

#include "metabeam/lti/frf_matrix.h"

namespace metabeam::io::internal {

enum class MatVersion { kV5, kV73 };

// Cells inside structs inside cells…: real files nest a few levels; garbage may claim thousands.
inline constexpr int kMaxNesting = 32;

// What the check of a file found out.
struct FileFacts {
  MatVersion version = MatVersion::kV5;
  // The most bytes any one variable can decode to: the file's size, or for compressed content
  // zlib's largest expansion (1032:1) of it. v7.3 files may be compressed by HDF5 alike.
  size_t max_variable_bytes = 0;
};

// Reads the file at `path` and checks its header (and for v5 its structure).
// @throws std::invalid_argument naming the file if it cannot be read, is not a MAT v5 or v7.3
//         file, or its structure is truncated or corrupted (naming the byte offset).
FileFacts CheckMatFile(const std::string& path);

// Checks every object of the HDF5 part of the v7.3 file at `path` that matio may read (through
// links or object references): its elements must be of a size a MAT file uses and their total at
// most `max_variable_bytes` (mat73_check.cc). The MAT reader calls it, in the child process that
// reads a v7.3 file (frf_mat_read.cc), before matio reads anything.
// @throws std::invalid_argument naming the file and the object otherwise.
void CheckHdf5Part(const std::string& path, size_t max_variable_bytes);

// ReadFrfMat and DescribeFrfMat in this process, whatever the version (frf_mat_read.cc). The
// public functions read v7.3 files through these in a child process; the fuzz target calls them
// directly, so that the fuzzer sees the coverage of the whole reader.
lti::FrfMatrix ReadFrfMatInProcess(const std::string& path);
std::string DescribeFrfMatInProcess(const std::string& path);

}  // namespace metabeam::io::internal
