#pragma once
/// @file
/// Named numeric arrays and texts as a MATLAB MAT file, for data that are not an FRF matrix
/// (the report's `data.mat`, with every array behind its figures).

#include <cstddef>
#include <string>
#include <vector>

namespace metabeam::io {

/// One variable of WriteMatArrays: a real or complex double array in MATLAB's column-major
/// order, or (non-empty `text`) a char row.
struct MatArray {
  std::string name;          ///< a MATLAB name: a letter, then letters, digits or _ (≤ 63)
  std::vector<size_t> dims;  ///< at least 2, e.g. {F, 1} for a column
  std::vector<double> re;    ///< the values (product of dims)
  std::vector<double> im;    ///< empty for a real array, else as many as re
  std::string text;          ///< a char row instead of numbers (UTF-8, stored as UTF-16)
};

/// Writes named arrays as an uncompressed MAT v5 file (MATLAB, Octave, scipy.io.loadmat) with
/// a fixed header text, so that the same arrays always give the same bytes; atomically, to a
/// temporary name committed with io::CommitAtomically (atomic_file.h).
/// @throws std::invalid_argument naming the variable for a bad name, a repeated name or values
///         that do not match the dimensions; naming the path if it cannot be written;
///         std::runtime_error if matio fails while writing.
void WriteMatArrays(const std::vector<MatArray>& arrays, const std::string& path);

}  // namespace metabeam::io
