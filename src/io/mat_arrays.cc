#include "metabeam/io/mat_arrays.h"

#include <fmt/format.h>
#include <matio.h>

#include <algorithm>
#include <cctype>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/internal/mat_handle.h"

namespace metabeam::io {
namespace {

using internal::MatVar;

}  // namespace

void WriteMatArrays(const std::vector<MatArray>& arrays, const std::string& path) {
  std::set<std::string> names;
  for (const MatArray& a : arrays) {
    const bool valid_name = !a.name.empty() && a.name.size() <= 63 &&
                            std::isalpha(static_cast<unsigned char>(a.name[0])) &&
                            std::all_of(a.name.begin(), a.name.end(), [](char c) {
                              return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
                            });
    if (!valid_name) {
      throw std::invalid_argument(fmt::format(
          "WriteMatArrays(): '{}' is not a MATLAB variable name (a letter, then letters, digits "
          "or _, at most 63) (file {}).",
          a.name, path));
    }
    if (!names.insert(a.name).second) {
      throw std::invalid_argument(
          fmt::format("WriteMatArrays(): variable '{}' appears twice (file {}).", a.name, path));
    }
    if (!a.text.empty()) continue;
    size_t count = a.dims.empty() ? 0 : 1;
    for (size_t d : a.dims) count *= d;
    if (a.dims.size() < 2 || a.re.size() != count || (!a.im.empty() && a.im.size() != count)) {
      throw std::invalid_argument(fmt::format(
          "WriteMatArrays(): variable '{}' needs at least 2 dimensions whose product ({}) is the "
          "number of values ({}, imaginary {}) (file {}).",
          a.name, count, a.re.size(), a.im.size(), path));
    }
  }
  internal::WriteMat5Atomically(path, "WriteMatArrays()", "WriteMatArrays", [&](mat_t* mat) {
    internal::MatWriter w(mat, path);
    for (const MatArray& a : arrays) {
      if (!a.text.empty()) {
        w.Put(internal::MatWriter::Text(a.name.c_str(), a.text), a.name.c_str());
        continue;
      }
      std::vector<size_t> dims = a.dims;
      if (a.im.empty()) {
        w.Put(MatVar(Mat_VarCreate(a.name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE,
                                   static_cast<int>(dims.size()), dims.data(),
                                   const_cast<double*>(a.re.data()), 0)),
              a.name.c_str());
      } else {
        mat_complex_split_t split{const_cast<double*>(a.re.data()),
                                  const_cast<double*>(a.im.data())};
        w.Put(MatVar(Mat_VarCreate(a.name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE,
                                   static_cast<int>(dims.size()), dims.data(), &split,
                                   MAT_F_COMPLEX)),
              a.name.c_str());
      }
    }
  });
}

}  // namespace metabeam::io
