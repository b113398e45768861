#pragma once
// matio, wrapped for the MAT readers and writers: owning handles for files and variables, the
// capture of matio's log for messages, the description of a variable's header, the UTF-16 text
// of MATLAB char arrays, and writing a MAT v5 file atomically.

#include <matio.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace metabeam::io::internal {

struct MatCloser {
  void operator()(mat_t* mat) const {
    if (mat != nullptr) Mat_Close(mat);
  }
};
using MatFile = std::unique_ptr<mat_t, MatCloser>;

struct VarFreer {
  void operator()(matvar_t* var) const { Mat_VarFree(var); }
};
using MatVar = std::unique_ptr<matvar_t, VarFreer>;

// Installs the capture of matio's log (once per process) and clears this thread's log.
void InstallMatioLog();
// Clears what matio said on this thread.
void ClearMatioLog();
// " (matio: ...)" when matio said something since the log was last cleared, else ""; clears it.
std::string MatioSays();

// MATLAB's name of the variable's class: "double", "char", "cell", "logical", ….
const char* ClassName(const matvar_t& v);
// The dimensions, e.g. "2×3×5" ("0×0" for none).
std::string Dims(const matvar_t& v);
// The number of elements, or nullopt if the product overflows.
std::optional<size_t> NumElements(const matvar_t& v);
// The number of elements, 0 if the product overflows.
size_t NumElementsOrZero(const matvar_t& v);
// "class dims" as MATLAB's whos would say it, e.g. "complex double 2×3×5".
std::string Describe(const matvar_t& v);

// MATLAB stores char arrays as UTF-16 code units; metabeam's strings are UTF-8. An unpaired
// surrogate becomes U+FFFD.
std::string Utf16ToUtf8(const uint16_t* units, size_t n);
// Bytes that are not well-formed UTF-8 become U+FFFD, so every string can be written.
std::vector<uint16_t> Utf8ToUtf16(const std::string& s);

// Creates the variables of a MAT v5 file; the file and `path` name it in messages.
class MatWriter {
 public:
  MatWriter(mat_t* mat, const std::string& path) : mat_(mat), path_(path) {}

  // Writes `v` uncompressed. @throws std::runtime_error naming `name` if v is null or matio
  // fails.
  void Put(MatVar v, const char* name);

  // A real double rows×cols array (matio copies the data).
  static MatVar Doubles(const char* name, size_t rows, size_t cols, const double* data);
  // A char row (UTF-16).
  static MatVar Text(const char* name, const std::string& s);
  // A column cell array of char rows, as MATLAB's InputName.
  static MatVar Texts(const char* name, const std::vector<std::string>& texts);

 private:
  mat_t* mat_;
  const std::string& path_;
};

// Writes a MAT v5 file through `write` (which puts the variables), with the header text
// "MATLAB 5.0 MAT-file, Platform: metabeam, Created by: metabeam <creator>" (fixed, unlike
// matio's default with the date, so that the output is reproducible; it starts as MATLAB's own
// does), to a temporary name beside `path` that is then committed atomically
// (io/atomic_file.h): a failure leaves `path` as it was and no file behind. `who` names the
// caller in messages.
// @throws std::invalid_argument naming the path if it cannot be created or replaced;
//         std::runtime_error if matio fails or a sync fails; whatever `write` throws.
void WriteMat5Atomically(const std::string& path, const char* who, const std::string& creator,
                         const std::function<void(mat_t*)>& write);

}  // namespace metabeam::io::internal
