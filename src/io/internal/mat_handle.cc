#include "io/internal/mat_handle.h"

#include <fmt/format.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <stdexcept>

#include "io/internal/text.h"
#include "metabeam/io/atomic_file.h"

namespace metabeam::io::internal {
namespace {

// matio reports why it failed only through its logging hook, and HDF5 (for v7.3 files) prints
// its error stack to stderr unless matio installs its own handler. Collecting both per thread
// keeps stderr clean and lets the messages below quote matio. matio has one process-wide hook;
// nothing else in metabeam uses matio, so installing it once here takes nothing from anyone.
thread_local std::string matio_log;

extern "C" void CaptureMatioLog(int level, char* message) {
  if ((level & (MATIO_LOG_LEVEL_ERROR | MATIO_LOG_LEVEL_CRITICAL | MATIO_LOG_LEVEL_WARNING)) == 0 ||
      message == nullptr) {
    return;
  }
  // A corrupted HDF5 file can produce long error stacks; the first lines say enough.
  if (matio_log.size() > 400) return;
  if (!matio_log.empty()) matio_log += "; ";
  matio_log += message;
  for (char& c : matio_log) {
    if (c == '\n') c = ' ';
  }
}

void AppendUtf8(std::string& out, uint32_t cp) {
  if (cp < 0x80) {
    out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    out += static_cast<char>(0xC0 | (cp >> 6));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += static_cast<char>(0xE0 | (cp >> 12));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (cp >> 18));
    out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  }
}

}  // namespace

void InstallMatioLog() {
  static std::once_flag once;
  std::call_once(once, [] { Mat_LogInitFunc("metabeam", &CaptureMatioLog); });
  matio_log.clear();
}

// " (matio: ...)" when matio said something since InstallMatioLog(), else "".
std::string MatioSays() {
  std::string said = matio_log.empty() ? "" : fmt::format(" (matio: {})", matio_log);
  matio_log.clear();
  return said;
}

void ClearMatioLog() { matio_log.clear(); }

const char* ClassName(const matvar_t& v) {
  if (v.isLogical) return "logical";
  switch (v.class_type) {
    case MAT_C_EMPTY:
      return "empty";
    case MAT_C_CELL:
      return "cell";
    case MAT_C_STRUCT:
      return "struct";
    case MAT_C_OBJECT:
      return "object";
    case MAT_C_CHAR:
      return "char";
    case MAT_C_SPARSE:
      return "sparse";
    case MAT_C_DOUBLE:
      return "double";
    case MAT_C_SINGLE:
      return "single";
    case MAT_C_INT8:
      return "int8";
    case MAT_C_UINT8:
      return "uint8";
    case MAT_C_INT16:
      return "int16";
    case MAT_C_UINT16:
      return "uint16";
    case MAT_C_INT32:
      return "int32";
    case MAT_C_UINT32:
      return "uint32";
    case MAT_C_INT64:
      return "int64";
    case MAT_C_UINT64:
      return "uint64";
    case MAT_C_FUNCTION:
      return "function_handle";
    case MAT_C_OPAQUE:
      return "opaque";
  }
  return "unknown";
}

std::string Dims(const matvar_t& v) {
  if (v.rank <= 0 || v.dims == nullptr) return "0×0";
  std::string s;
  for (int d = 0; d < v.rank; ++d) s += fmt::format("{}{}", d ? "×" : "", v.dims[d]);
  return s;
}

std::optional<size_t> NumElements(const matvar_t& v) {
  if (v.rank <= 0 || v.dims == nullptr) return 0;
  size_t n = 1;
  for (int d = 0; d < v.rank; ++d) {
    if (v.dims[d] != 0 && n > SIZE_MAX / v.dims[d]) return std::nullopt;
    n *= v.dims[d];
  }
  return n;
}

size_t NumElementsOrZero(const matvar_t& v) { return NumElements(v).value_or(0); }

// "class dims" as MATLAB's whos would say it, e.g. "complex double 2×3×5".
std::string Describe(const matvar_t& v) {
  return fmt::format("{}{} {}", v.isComplex ? "complex " : "", ClassName(v), Dims(v));
}

std::string Utf16ToUtf8(const uint16_t* units, size_t n) {
  std::string out;
  for (size_t i = 0; i < n; ++i) {
    uint32_t cp = units[i];
    if (cp >= 0xD800 && cp < 0xDC00 && i + 1 < n && units[i + 1] >= 0xDC00 &&
        units[i + 1] < 0xE000) {
      cp = 0x10000 + ((cp - 0xD800) << 10) + (units[i + 1] - 0xDC00);
      ++i;
    } else if (cp >= 0xD800 && cp < 0xE000) {
      cp = 0xFFFD;  // an unpaired surrogate
    }
    AppendUtf8(out, cp);
  }
  return out;
}

std::vector<uint16_t> Utf8ToUtf16(const std::string& s) {
  std::vector<uint16_t> out;
  for (size_t i = 0; i < s.size();) {
    uint32_t cp = 0xFFFD;
    size_t len = DecodeUtf8(s, i, &cp);
    if (len == 0) {
      cp = 0xFFFD;
      len = 1;
    }
    if (cp >= 0x10000) {
      out.push_back(static_cast<uint16_t>(0xD800 + ((cp - 0x10000) >> 10)));
      out.push_back(static_cast<uint16_t>(0xDC00 + ((cp - 0x10000) & 0x3FF)));
    } else {
      out.push_back(static_cast<uint16_t>(cp));
    }
    i += len;
  }
  return out;
}

void MatWriter::Put(MatVar v, const char* name) {
  if (v == nullptr || Mat_VarWrite(mat_, v.get(), MAT_COMPRESSION_NONE) != 0) {
    throw std::runtime_error(
        fmt::format("WriteFrfMat(): matio failed to write variable '{}' "
                    "(file {}){}.",
                    name, path_, MatioSays()));
  }
}

MatVar MatWriter::Doubles(const char* name, size_t rows, size_t cols, const double* data) {
  size_t dims[2] = {rows, cols};
  return MatVar(
      Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, const_cast<double*>(data), 0));
}

MatVar MatWriter::Text(const char* name, const std::string& s) {
  std::vector<uint16_t> units = Utf8ToUtf16(s);
  size_t dims[2] = {units.empty() ? 0u : 1u, units.size()};
  return MatVar(Mat_VarCreate(name, MAT_C_CHAR, MAT_T_UINT16, 2, dims,
                              units.empty() ? nullptr : units.data(), 0));
}

MatVar MatWriter::Texts(const char* name, const std::vector<std::string>& texts) {
  size_t dims[2] = {texts.size(), 1};
  MatVar cell(Mat_VarCreate(name, MAT_C_CELL, MAT_T_CELL, 2, dims, nullptr, 0));
  if (!cell) return nullptr;
  for (size_t e = 0; e < texts.size(); ++e) {
    MatVar t = Text(nullptr, texts[e]);
    if (!t) return nullptr;
    // The cell takes ownership of its elements.
    Mat_VarSetCell(cell.get(), static_cast<int>(e), t.release());
  }
  return cell;
}

void WriteMat5Atomically(const std::string& path, const char* who, const std::string& creator,
                         const std::function<void(mat_t*)>& write) {
  InstallMatioLog();
  const std::string header =
      "MATLAB 5.0 MAT-file, Platform: metabeam, Created by: metabeam " + creator;
  // matio writes by path: the output layer hands it the temporary to create and commits it
  // (atomically over a regular file, or through a device or FIFO).
  bool from_writer = false;  // what the writer throws propagates as it is
  auto create = [&](const std::string& tmp) {
    from_writer = true;
    errno = 0;
    MatFile mat(Mat_CreateVer(tmp.c_str(), header.c_str(), MAT_FT_MAT5));
    if (!mat) {
      const int err = errno;
      throw std::invalid_argument(fmt::format("{}: cannot write '{}': {}{}.", who, path,
                                              err ? std::strerror(err) : "cannot create the file",
                                              MatioSays()));
    }
    try {
      write(mat.get());
    } catch (...) {
      mat.reset();
      throw;
    }
    if (Mat_Close(mat.release()) != 0) {
      throw std::runtime_error(
          fmt::format("{}: cannot write '{}': closing the file failed{}.", who, path, MatioSays()));
    }
    from_writer = false;
  };
  try {
    WriteFileWith(path, create);
  } catch (const std::invalid_argument& e) {
    if (from_writer) throw;
    throw std::invalid_argument(fmt::format("{}: {}", who, e.what()));
  } catch (const std::runtime_error& e) {
    if (from_writer) throw;
    throw std::runtime_error(fmt::format("{}: {}", who, e.what()));
  }
}

}  // namespace metabeam::io::internal
