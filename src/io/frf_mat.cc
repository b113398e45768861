#include "metabeam/io/frf_mat.h"

#include <fmt/format.h>
#include <matio.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <iterator>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "io/internal/printable.h"
#include "metabeam/lti/frequency_grid.h"

namespace metabeam::io {
namespace {

using internal::Printable;
using internal::Shown;

// ---------------------------------------------------------------------------------------------
// matio plumbing.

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

// The number of elements, or nullopt if the product overflows.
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

// ---------------------------------------------------------------------------------------------
// Text conversions. MATLAB stores char arrays as UTF-16 code units; metabeam's strings are UTF-8.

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

// Invalid UTF-8 bytes become U+FFFD, so every string can be written.
std::vector<uint16_t> Utf8ToUtf16(const std::string& s) {
  std::vector<uint16_t> out;
  const auto* b = reinterpret_cast<const unsigned char*>(s.data());
  const size_t n = s.size();
  for (size_t i = 0; i < n;) {
    uint32_t cp = 0xFFFD;
    int len = 1;
    if (b[i] < 0x80) {
      cp = b[i];
    } else {
      const int need = (b[i] >> 5) == 0x6    ? 2
                       : (b[i] >> 4) == 0xE  ? 3
                       : (b[i] >> 3) == 0x1E ? 4
                                             : 0;
      if (need > 0 && i + need <= n) {
        uint32_t v = b[i] & (0x7F >> need);
        bool ok = true;
        for (int t = 1; t < need; ++t) {
          ok = ok && (b[i + t] >> 6) == 0x2;
          v = (v << 6) | (b[i + t] & 0x3F);
        }
        const uint32_t min = need == 2 ? 0x80 : need == 3 ? 0x800 : 0x10000;
        if (ok && v >= min && v <= 0x10FFFF && !(v >= 0xD800 && v < 0xE000)) {
          cp = v;
          len = need;
        }
      }
    }
    if (cp >= 0x10000) {
      out.push_back(static_cast<uint16_t>(0xD800 + ((cp - 0x10000) >> 10)));
      out.push_back(static_cast<uint16_t>(0xDC00 + ((cp - 0x10000) & 0x3FF)));
    } else {
      out.push_back(static_cast<uint16_t>(cp));
    }
    i += static_cast<size_t>(len);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// The MAT header and, for v5, the element structure, checked before matio parses anything.
//
// matio trusts the sizes and dimensions it reads: a flipped byte in a tag or a dimension makes it
// allocate gigabytes (or, from an underflowed size, calloc 2^64 − x bytes) and recurse into
// garbage; under AddressSanitizer these allocations abort the process. Walking every tag of the
// file first, against the bytes that actually remain, turns these cases into one clear message.
// Compressed (miCOMPRESSED) variables are decompressed here with zlib (which matio links; Debian's
// matio.pc lists -lz) and their content walked the same way, so a stream that zlib refuses or
// whose content is inconsistent never reaches matio either.

enum class MatVersion { kV5, kV73 };

constexpr size_t kHeaderBytes = 128;
constexpr uint32_t kMiInt8 = 1, kMiUint8 = 2, kMiInt16 = 3, kMiUint16 = 4, kMiInt32 = 5,
                   kMiUint32 = 6, kMiSingle = 7, kMiDouble = 9, kMiInt64 = 12, kMiUint64 = 13,
                   kMiMatrix = 14, kMiCompressed = 15, kMiUtf8 = 16, kMiUtf16 = 17, kMiUtf32 = 18;
constexpr uint32_t kClassCell = 1, kClassStruct = 2, kClassObject = 3, kClassChar = 4,
                   kClassSparse = 5, kClassDouble = 6, kClassUint64 = 15;
constexpr uint32_t kFlagComplex = 0x0800;
// Cells inside structs inside cells…: real files nest a few levels; garbage may claim thousands.
constexpr int kMaxNesting = 32;
// zlib's largest expansion: deflate cannot encode more than 1032 output bytes per input byte.
constexpr size_t kMaxDeflateRatio = 1032;

size_t NumericSize(uint32_t type) {
  switch (type) {
    case kMiInt8:
    case kMiUint8:
    case kMiUtf8:
      return 1;
    case kMiInt16:
    case kMiUint16:
    case kMiUtf16:
      return 2;
    case kMiInt32:
    case kMiUint32:
    case kMiSingle:
    case kMiUtf32:
      return 4;
    case kMiDouble:
    case kMiInt64:
    case kMiUint64:
      return 8;
    default:
      return 0;
  }
}

// The decompressed content of a miCOMPRESSED element, at most `cap` bytes. Sets `error` (and
// returns what was decoded) if zlib finds the stream corrupted or cut off, or it exceeds `cap`.
std::string Inflate(const char* data, uint32_t n, size_t cap, std::string* error) {
  z_stream zs{};
  if (inflateInit(&zs) != Z_OK) {
    *error = "zlib cannot be initialised";
    return {};
  }
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data));
  zs.avail_in = n;
  std::string out;
  char buffer[16384];
  int ret = Z_OK;
  while (ret != Z_STREAM_END) {
    zs.next_out = reinterpret_cast<Bytef*>(buffer);
    zs.avail_out = sizeof buffer;
    ret = inflate(&zs, Z_NO_FLUSH);
    out.append(buffer, sizeof buffer - zs.avail_out);
    if (ret == Z_BUF_ERROR || (ret == Z_OK && zs.avail_in == 0 && zs.avail_out != 0)) {
      *error = "its compressed data end before the zlib stream does";
      break;
    }
    if (ret != Z_OK && ret != Z_STREAM_END) {
      *error = fmt::format("zlib cannot decompress it ({})", zs.msg ? zs.msg : "corrupted data");
      break;
    }
    if (out.size() > cap) {
      *error = "it decompresses to more than zlib's largest expansion of its size";
      break;
    }
  }
  inflateEnd(&zs);
  return out;
}

class Mat5Checker {
 public:
  // `context` says, in messages, where `bytes` are (e.g. inside which compressed variable).
  Mat5Checker(const std::string& bytes, bool swap, const std::string& path,
              std::string context = "")
      : b_(bytes), swap_(swap), path_(path), context_(std::move(context)) {}

  void CheckFile() {
    size_t pos = kHeaderBytes;
    int index = 0;
    while (pos < b_.size()) {
      ++index;
      if (b_.size() - pos < 8) {
        Fail(pos, fmt::format("variable #{} is cut off: {} bytes remain for its 8-byte tag", index,
                              b_.size() - pos));
      }
      const uint32_t type = U32(pos), nbytes = U32(pos + 4);
      if (type != kMiMatrix && type != kMiCompressed) {
        Fail(pos, fmt::format("variable #{} has data type {}; a MAT v5 file holds only matrices "
                              "(14) and compressed matrices (15)",
                              index, type));
      }
      if (nbytes > b_.size() - pos - 8) {
        Fail(pos, fmt::format("variable #{} declares {} bytes but only {} remain (the file is "
                              "truncated or corrupted)",
                              index, nbytes, b_.size() - pos - 8));
      }
      if (type == kMiMatrix) {
        CheckMatrix(pos + 8, pos + 8 + nbytes, 0);
      } else {
        // matio inflates as it parses and trusts what comes out; decompress and check it first.
        std::string error;
        const std::string inflated =
            Inflate(b_.data() + pos + 8, nbytes, kMaxDeflateRatio * nbytes + 1024, &error);
        if (!error.empty())
          Fail(pos, fmt::format("variable #{} is compressed but {}", index, error));
        Mat5Checker inner(inflated, swap_, path_,
                          fmt::format(" of compressed variable #{} after decompression", index));
        inner.CheckSingleMatrix();
        compressed_ = true;
      }
      pos += 8 + static_cast<size_t>(nbytes);
    }
  }

  // The decompressed content of a compressed variable: one miMATRIX element.
  void CheckSingleMatrix() {
    const Tag t = ReadTag(0, b_.size());
    if (t.type != kMiMatrix) {
      Fail(0,
           fmt::format("a compressed variable holds data type {}; expected a matrix (14)", t.type));
    }
    CheckMatrix(t.data, t.data + t.nbytes, 0);
  }

  // Whether some variable is compressed (after CheckFile()).
  bool compressed() const { return compressed_; }

 private:
  struct Tag {
    uint32_t type;
    uint32_t nbytes;
    size_t data;  // offset of the data
    size_t next;  // offset of the next element
  };

  [[noreturn]] void Fail(size_t pos, const std::string& what) const {
    throw std::invalid_argument(Printable(
        fmt::format("ReadFrfMat(): {} at byte {}{} (file {}).", what, pos, context_, path_)));
  }

  uint32_t U32(size_t pos) const {
    uint32_t v;
    std::memcpy(&v, b_.data() + pos, 4);
    return swap_ ? __builtin_bswap32(v) : v;
  }

  // One data element within [pos, end), in either the long or the small (≤ 4 bytes) format.
  Tag ReadTag(size_t pos, size_t end) const {
    if (end - pos < 8) Fail(pos, "a data element is cut off");
    const uint32_t first = U32(pos);
    if ((first >> 16) != 0) {
      const uint32_t nbytes = first >> 16;
      if (nbytes > 4)
        Fail(pos, fmt::format("a small data element declares {} bytes (at most 4)", nbytes));
      return {first & 0xFFFF, nbytes, pos + 4, pos + 8};
    }
    const uint32_t nbytes = U32(pos + 4);
    const size_t padded = (static_cast<size_t>(nbytes) + 7) / 8 * 8;
    if (nbytes > end - pos - 8) {
      Fail(pos, fmt::format("a data element declares {} bytes but its matrix has only {} left",
                            nbytes, end - pos - 8));
    }
    return {first, nbytes, pos + 8, std::min(end, pos + 8 + padded)};
  }

  // The content of one miMATRIX element, [begin, end).
  void CheckMatrix(size_t begin, size_t end, int depth) {
    if (depth > kMaxNesting) Fail(begin, "cell arrays or structs are nested too deeply");
    if (begin == end) return;  // an empty matrix, as MATLAB writes for empty cells
    const Tag flags = ReadTag(begin, end);
    if (flags.type != kMiUint32 || flags.nbytes != 8) {
      Fail(begin, "a matrix does not start with its array flags (8 bytes of type miUINT32)");
    }
    const uint32_t klass = U32(flags.data) & 0xFF;
    const bool is_complex = (U32(flags.data) & kFlagComplex) != 0;
    const Tag dims = ReadTag(flags.next, end);
    if (dims.type != kMiInt32 || dims.nbytes % 4 != 0 || dims.nbytes < 8) {
      Fail(flags.next, "a matrix has no valid dimensions (at least two miINT32 values)");
    }
    // Every element needs at least one byte (or, for cells and structs, an 8-byte tag), so a
    // product larger than the file is corruption; checking it here also rules out overflow.
    const size_t limit = b_.size();
    size_t numel = 1;
    for (uint32_t d = 0; d < dims.nbytes / 4; ++d) {
      const auto dim = static_cast<int32_t>(U32(dims.data + 4 * d));
      if (dim < 0) Fail(dims.data, fmt::format("a matrix has a negative dimension {}", dim));
      if (dim != 0 && numel > limit / static_cast<size_t>(dim)) {
        Fail(dims.data, "a matrix's dimensions claim more elements than the file has bytes");
      }
      numel *= static_cast<size_t>(dim);
    }
    const Tag name = ReadTag(dims.next, end);
    if (name.type != kMiInt8 && name.type != kMiUint8) {
      Fail(dims.next, "a matrix has no name element (miINT8)");
    }
    size_t pos = name.next;
    if (klass == kClassCell) {
      for (size_t e = 0; e < numel; ++e) pos = CheckNestedMatrix(pos, end, depth);
    } else if (klass == kClassStruct || klass == kClassObject) {
      if (klass == kClassObject) pos = ReadTag(pos, end).next;  // the class name
      const Tag length = ReadTag(pos, end);
      if (length.type != kMiInt32 || length.nbytes != 4) {
        Fail(pos, "a struct has no field-name length (one miINT32)");
      }
      const uint32_t field_length = U32(length.data);
      const Tag names = ReadTag(length.next, end);
      if (field_length == 0 || names.type != kMiInt8 || names.nbytes % field_length != 0) {
        Fail(length.next, "a struct's field names do not match their declared length");
      }
      const size_t fields = names.nbytes / field_length;
      if (fields != 0 && numel > (end - names.next) / 8 / fields) {
        Fail(names.next, "a struct claims more fields than its bytes can hold");
      }
      pos = names.next;
      for (size_t e = 0; e < numel * fields; ++e) pos = CheckNestedMatrix(pos, end, depth);
    } else if (klass == kClassSparse) {
      // ir, jc, the real values and maybe the imaginary ones: each must fit.
      for (int part = 0; part < (is_complex ? 4 : 3) && pos < end; ++part) {
        pos = ReadTag(pos, end).next;
      }
    } else if (klass == kClassChar) {
      const Tag text = ReadTag(pos, end);
      const size_t unit = NumericSize(text.type);
      if (unit == 0 || unit == 8 || text.nbytes < numel * (unit == 1 ? 1 : unit)) {
        Fail(pos, fmt::format("a char array's data (type {}, {} bytes) does not hold its {} "
                              "characters",
                              text.type, text.nbytes, numel));
      }
    } else if (klass >= kClassDouble && klass <= kClassUint64) {
      for (int part = 0; part < (is_complex ? 2 : 1); ++part) {
        const Tag data = ReadTag(pos, end);
        const size_t unit = NumericSize(data.type);
        if (unit == 0 || data.type == kMiUtf8 || data.type == kMiUtf16 || data.type == kMiUtf32 ||
            data.nbytes != numel * unit) {
          Fail(pos, fmt::format("a numeric matrix's {} part (type {}, {} bytes) does not hold "
                                "its {} elements",
                                part == 0 ? "real" : "imaginary", data.type, data.nbytes, numel));
        }
        pos = data.next;
      }
    }
    // Function handles, opaque objects and unknown classes are only bounded; ReadFrfMat never
    // reads their content.
  }

  // One miMATRIX element inside a cell or struct; returns the offset after it.
  size_t CheckNestedMatrix(size_t pos, size_t end, int depth) {
    const Tag t = ReadTag(pos, end);
    if (t.type != kMiMatrix) {
      Fail(pos, fmt::format("an element of a cell or struct has data type {}; expected a matrix "
                            "(14)",
                            t.type));
    }
    CheckMatrix(t.data, t.data + t.nbytes, depth + 1);
    return t.next;
  }

  const std::string& b_;
  const bool swap_;
  const std::string& path_;
  const std::string context_;
  bool compressed_ = false;
};

// What the check of a file found out.
struct FileFacts {
  MatVersion version = MatVersion::kV5;
  // The most bytes any one variable can decode to: the file's size, or for compressed content
  // zlib's largest expansion (1032:1) of it. v7.3 files may be compressed by HDF5 alike.
  size_t max_variable_bytes = 0;
};

// Reads the file and checks its header (and for v5 its structure).
FileFacts CheckFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw std::invalid_argument(
        fmt::format("ReadFrfMat(): cannot read '{}': {}.", path, std::strerror(errno)));
  }
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) {
    throw std::invalid_argument(fmt::format("ReadFrfMat(): cannot read '{}'.", path));
  }
  if (bytes.size() < kHeaderBytes) {
    throw std::invalid_argument(fmt::format(
        "ReadFrfMat(): '{}' is not a MAT v5 or v7.3 file: it has {} bytes, fewer than the "
        "128-byte header.",
        path, bytes.size()));
  }
  const char e0 = bytes[126], e1 = bytes[127];
  const bool native = e0 == 'I' && e1 == 'M', swapped = e0 == 'M' && e1 == 'I';
  if (!native && !swapped) {
    throw std::invalid_argument(fmt::format(
        "ReadFrfMat(): '{}' is not a MAT v5 or v7.3 file: bytes 126–127 must be the endian "
        "indicator 'IM' or 'MI' (MAT v4 files are not supported).",
        path));
  }
  const auto v0 = static_cast<unsigned char>(bytes[124]),
             v1 = static_cast<unsigned char>(bytes[125]);
  const unsigned version = native ? (v0 | (v1 << 8)) : ((v0 << 8) | v1);
  if (version == 0x0200) {
    static const char kHdf5Signature[] = "\x89HDF\r\n\x1a\n";
    if (bytes.size() < 520 || std::memcmp(bytes.data() + 512, kHdf5Signature, 8) != 0) {
      throw std::invalid_argument(fmt::format(
          "ReadFrfMat(): '{}' has a MAT v7.3 header but no HDF5 signature at byte 512 (the file "
          "is truncated or corrupted).",
          path));
    }
    return {MatVersion::kV73, bytes.size() * kMaxDeflateRatio};
  }
  if (version != 0x0100) {
    throw std::invalid_argument(fmt::format(
        "ReadFrfMat(): '{}' has MAT version 0x{:04x} in its header; expected 0x0100 (v5) or "
        "0x0200 (v7.3).",
        path, version));
  }
  Mat5Checker checker(bytes, swapped, path);
  checker.CheckFile();
  return {MatVersion::kV5, bytes.size() * (checker.compressed() ? kMaxDeflateRatio : 1)};
}

MatFile OpenChecked(const std::string& path, FileFacts* facts) {
  *facts = CheckFile(path);
  InstallMatioLog();
  mat_t* mat = Mat_Open(path.c_str(), MAT_ACC_RDONLY);
  if (mat == nullptr) {
    throw std::invalid_argument(Printable(fmt::format(
        "ReadFrfMat(): matio cannot open '{}'{}{}.", path,
        facts->version == MatVersion::kV73 ? " as a MAT v7.3 (HDF5) file; this needs a matio built "
                                             "with HDF5 support"
                                           : "",
        MatioSays())));
  }
  return MatFile(mat);
}

// The variables' headers (name, class, dimensions), in file order.
std::vector<MatVar> ListVariables(mat_t* mat) {
  std::vector<MatVar> vars;
  Mat_Rewind(mat);
  // A corrupted v7.3 file can list garbage; real FRF files have a few dozen variables at most.
  constexpr size_t kMaxVariables = 10000;
  while (vars.size() < kMaxVariables) {
    matvar_t* v = Mat_VarReadNextInfo(mat);
    if (v == nullptr) break;
    vars.emplace_back(v);
  }
  Mat_Rewind(mat);
  return vars;
}

// The bytes matio would allocate to read the data of a variable whose header is `info`,
// saturating at SIZE_MAX. The headers of cells and struct fields are part of their parent's.
size_t ClaimedBytes(const matvar_t& info, int depth = 0) {
  const std::optional<size_t> numel = NumElements(info);
  if (!numel || depth > kMaxNesting) return SIZE_MAX;
  const auto times = [](size_t a, size_t b) {
    return b != 0 && a > SIZE_MAX / b ? SIZE_MAX : a * b;
  };
  const auto plus = [](size_t a, size_t b) { return a > SIZE_MAX - b ? SIZE_MAX : a + b; };
  if (info.class_type == MAT_C_CELL || info.class_type == MAT_C_STRUCT) {
    const size_t fields = info.class_type == MAT_C_STRUCT
                              ? Mat_VarGetNumberOfFields(const_cast<matvar_t*>(&info))
                              : 1;
    const size_t children = times(*numel, fields);
    size_t total = times(children, sizeof(matvar_t*));
    if (info.data != nullptr && total != SIZE_MAX) {
      auto* const* child = static_cast<matvar_t* const*>(info.data);
      for (size_t c = 0; c < children; ++c) {
        if (child[c] != nullptr) total = plus(total, ClaimedBytes(*child[c], depth + 1));
      }
    }
    return total;
  }
  const size_t element = std::max<size_t>(Mat_SizeOfClass(info.class_type), 1);
  return times(times(*numel, element), info.isComplex ? 2 : 1);
}

// Whether ReadFrfMat reads this class's data; for others the header says enough to refuse it.
bool ReadsData(matio_classes c) {
  return c == MAT_C_DOUBLE || c == MAT_C_SINGLE || c == MAT_C_CHAR || c == MAT_C_CELL ||
         (c >= MAT_C_INT8 && c <= MAT_C_UINT64);
}

// ---------------------------------------------------------------------------------------------
// Reading.

class Reader {
 public:
  explicit Reader(const std::string& path) : path_(path) {
    file_ = OpenChecked(path, &facts_);
    infos_ = ListVariables(file_.get());
  }

  MatVersion version() const { return facts_.version; }
  // Every variable's header, in file order.
  const std::vector<MatVar>& infos() const { return infos_; }

  [[noreturn]] void Fail(const std::string& what) const {
    throw std::invalid_argument(Printable(fmt::format("ReadFrfMat(): {} (file {}).", what, path_)));
  }

  // The header of the variable `name`, or null.
  const matvar_t* Info(const std::string& name) const {
    for (const auto& v : infos_) {
      if (v->name != nullptr && name == v->name) return v.get();
    }
    return nullptr;
  }

  // The whole variable, or null if the file has none of that name. For classes ReadFrfMat never
  // reads (struct, sparse, …) only the header, which is enough to refuse the variable.
  MatVar Read(const std::string& name) {
    const matvar_t* info = Info(name);
    if (info == nullptr) return nullptr;
    // A corrupted dimension can claim terabytes; matio would try to allocate them.
    if (ClaimedBytes(*info) > facts_.max_variable_bytes) {
      Fail(
          fmt::format("variable '{}' ({}) claims more data than the file can hold; the file is "
                      "corrupted",
                      name, Describe(*info)));
    }
    matio_log.clear();
    MatVar v(ReadsData(info->class_type) ? Mat_VarRead(file_.get(), name.c_str())
                                         : Mat_VarReadInfo(file_.get(), name.c_str()));
    if (v == nullptr) {
      Fail(fmt::format("variable '{}' cannot be read; the file is corrupted{}", name, MatioSays()));
    }
    if (!NumElements(*v)) Fail(fmt::format("variable '{}' has impossible dimensions", name));
    return v;
  }

  // A real double array's values; `what` names it in messages (e.g. "Frequency").
  std::vector<double> Doubles(const matvar_t& v, const std::string& what) const {
    if (v.class_type != MAT_C_DOUBLE || v.isLogical) {
      Fail(fmt::format("{} must be of class double; got {}", what, Describe(v)));
    }
    if (v.isComplex) Fail(fmt::format("{} must be real; got {}", what, Describe(v)));
    const size_t n = NumElementsOrZero(v);
    if (n == 0) return {};
    if (v.data == nullptr || v.data_type != MAT_T_DOUBLE || v.nbytes < n * sizeof(double)) {
      Fail(fmt::format("{} has no readable data", what));
    }
    const auto* d = static_cast<const double*>(v.data);
    return std::vector<double>(d, d + n);
  }

  // A char row vector as UTF-8, or nullopt if `v` is not one.
  static std::optional<std::string> Text(const matvar_t& v) {
    if (v.class_type != MAT_C_CHAR) return std::nullopt;
    const size_t n = NumElementsOrZero(v);
    if (n == 0) return std::string();
    if (v.rank != 2 || v.dims[0] != 1 || v.data == nullptr || v.data_size <= 0) {
      return std::nullopt;
    }
    const size_t count = std::min(n, v.nbytes / static_cast<size_t>(v.data_size));
    switch (v.data_type) {
      case MAT_T_UINT16:
      case MAT_T_INT16:
      case MAT_T_UTF16:
        return Utf16ToUtf8(static_cast<const uint16_t*>(v.data), count);
      case MAT_T_UINT8:
      case MAT_T_INT8:
      case MAT_T_UTF8: {
        // For UTF-8 the bytes may outnumber the characters; take them all.
        const size_t bytes = v.data_type == MAT_T_UTF8 ? v.nbytes : count;
        return std::string(static_cast<const char*>(v.data), bytes);
      }
      default:
        return std::nullopt;
    }
  }

  std::optional<std::string> OptionalText(const std::string& name) {
    MatVar v = Read(name);
    if (!v) return std::nullopt;
    auto text = Text(*v);
    if (!text) Fail(fmt::format("{} must be a char row vector; got {}", name, Describe(*v)));
    return text;
  }

  // A cell array of `count` char rows (or, for count 1, a char row).
  std::optional<std::vector<std::string>> OptionalTexts(const std::string& name, size_t count,
                                                        const char* per) {
    MatVar v = Read(name);
    if (!v) return std::nullopt;
    if (v->class_type == MAT_C_CHAR && count == 1) {
      if (auto text = Text(*v)) return std::vector<std::string>{*text};
    }
    if (v->class_type != MAT_C_CELL) {
      Fail(fmt::format("{} must be a cell array of char with {} element{} (one per {}); got {}",
                       name, count, count == 1 ? "" : "s", per, Describe(*v)));
    }
    const size_t n = NumElementsOrZero(*v);
    if (n != count) {
      Fail(fmt::format("{} must have {} element{} (one per {}); got {} ({})", name, count,
                       count == 1 ? "" : "s", per, n, Dims(*v)));
    }
    std::vector<std::string> out;
    for (size_t e = 0; e < n; ++e) {
      matvar_t* cell = Mat_VarGetCell(v.get(), static_cast<int>(e));
      std::optional<std::string> text;
      if (cell != nullptr) text = Text(*cell);
      if (!text) {
        Fail(fmt::format("{}{{{}}} must be a char row vector; got {}", name, e + 1,
                         cell ? Describe(*cell) : "nothing"));
      }
      out.push_back(*text);
    }
    return out;
  }

  // A real double vector of `count` integers in [lo, hi].
  std::optional<std::vector<int>> OptionalInts(const std::string& name, size_t count, int lo,
                                               int hi, const char* per) {
    MatVar v = Read(name);
    if (!v) return std::nullopt;
    const std::vector<double> d = Doubles(*v, name);
    if (d.size() != count) {
      Fail(fmt::format("{} must have {} element{} (one per {}); got {} ({})", name, count,
                       count == 1 ? "" : "s", per, d.size(), Dims(*v)));
    }
    std::vector<int> out;
    for (size_t e = 0; e < d.size(); ++e) {
      if (!(d[e] == std::floor(d[e]) && d[e] >= lo && d[e] <= hi)) {
        Fail(fmt::format("{}({}) must be an integer in [{}, {}]; got {}", name, e + 1, lo, hi,
                         d[e]));
      }
      out.push_back(static_cast<int>(d[e]));
    }
    return out;
  }

 private:
  std::string path_;
  FileFacts facts_;
  MatFile file_;
  std::vector<MatVar> infos_;
};

// The grid for frequencies given in `unit` (see the header's list).
lti::FrequencyGrid GridFromUnit(Reader& r, const std::vector<double>& f, const std::string& unit,
                                const std::string& time_unit) {
  double to_rad_s = 0.0;  // 0 means: the values are rad/s already
  bool per_time_unit = false;
  if (unit == "Hz") {
    to_rad_s = lti::kTwoPi;
  } else if (unit == "kHz") {
    to_rad_s = lti::kTwoPi * 1e3;
  } else if (unit == "MHz") {
    to_rad_s = lti::kTwoPi * 1e6;
  } else if (unit == "rpm") {
    to_rad_s = lti::kTwoPi / 60.0;
  } else if (unit == "rad/s") {
  } else if (unit == "rad/TimeUnit") {
    per_time_unit = true;
  } else if (unit == "cycles/TimeUnit") {
    to_rad_s = lti::kTwoPi;
    per_time_unit = true;
  } else {
    r.Fail(
        fmt::format("FrequencyUnit must be one of 'Hz', 'kHz', 'MHz', 'rpm', 'rad/s', "
                    "'rad/TimeUnit', 'cycles/TimeUnit'; got '{}'",
                    Shown(unit)));
  }
  if (per_time_unit && !time_unit.empty() && time_unit != "seconds") {
    r.Fail(fmt::format("TimeUnit must be 'seconds' for FrequencyUnit '{}'; got '{}'", unit,
                       Shown(time_unit)));
  }
  Eigen::VectorXd omega(static_cast<Eigen::Index>(f.size()));
  for (size_t k = 0; k < f.size(); ++k) {
    // Hz goes through FromHz's own product, so that a grid written in Hz reads back identical.
    omega[static_cast<Eigen::Index>(k)] = to_rad_s == 0.0 ? f[k] : to_rad_s * f[k];
    if (!std::isfinite(omega[static_cast<Eigen::Index>(k)])) {
      r.Fail(fmt::format("Frequency({}) = {} {} is out of range", k + 1, f[k], unit));
    }
  }
  return lti::FrequencyGrid(std::move(omega));
}

FrfMatrix ReadWith(Reader& r) {
  const MatVar freq = r.Read("Frequency");
  if (!freq) {
    r.Fail("variable 'Frequency' is missing (an frd layout needs Frequency and ResponseData)");
  }
  const MatVar resp = r.Read("ResponseData");
  if (!resp) {
    r.Fail("variable 'ResponseData' is missing (an frd layout needs Frequency and ResponseData)");
  }

  // Frequency: a real vector, finite, ≥ 0 and strictly increasing.
  const std::vector<double> f = r.Doubles(*freq, "Frequency");
  if (freq->rank != 2 || (freq->dims[0] != 1 && freq->dims[1] != 1)) {
    r.Fail(fmt::format("Frequency must be a vector (F×1 or 1×F); got {}", Dims(*freq)));
  }
  if (f.empty()) r.Fail("Frequency must have at least one value; got 0×0");
  if (f.size() > static_cast<size_t>(INT_MAX)) r.Fail("Frequency has too many values");
  for (size_t k = 0; k < f.size(); ++k) {
    if (!std::isfinite(f[k]) || f[k] < 0.0) {
      r.Fail(fmt::format("Frequency({}) must be finite and >= 0; got {}", k + 1, f[k]));
    }
    if (k > 0 && !(f[k] > f[k - 1])) {
      r.Fail(fmt::format("Frequency must be strictly increasing; Frequency({}) = {} follows {}",
                         k + 1, f[k], f[k - 1]));
    }
  }
  const size_t F = f.size();

  // ResponseData: p×m×F, or the rank-2 shapes MATLAB leaves when it drops singleton dimensions.
  if (resp->class_type != MAT_C_DOUBLE || resp->isLogical) {
    r.Fail(fmt::format("ResponseData must be of class double; got {}", Describe(*resp)));
  }
  size_t p = 0, m = 0;
  const size_t* d = resp->dims;
  if (d == nullptr) r.Fail("ResponseData has no dimensions");
  if (resp->rank == 3 && d[2] == F) {
    p = d[0];
    m = d[1];
  } else if (resp->rank == 2 && F == 1) {
    p = d[0];
    m = d[1];
  } else if (resp->rank == 2 && ((d[0] == 1 && d[1] == F) || (d[0] == F && d[1] == 1))) {
    p = m = 1;
  } else {
    r.Fail(
        fmt::format("ResponseData must be p×m×{0} (F = {0}, the length of Frequency), or 1×{0} "
                    "or {0}×1 for one output and one input; got {1}",
                    F, Dims(*resp)));
  }
  if (p == 0 || m == 0 || p > 1u << 20 || m > 1u << 20) {
    r.Fail(fmt::format("ResponseData must have at least one output and one input; got {}",
                       Dims(*resp)));
  }
  // Read() checked that the element count does not overflow; it is p·m·F in every case above.
  const size_t n = NumElementsOrZero(*resp);
  if (resp->data == nullptr || resp->data_type != MAT_T_DOUBLE || resp->nbytes < n * 8) {
    r.Fail("ResponseData has no readable data");
  }
  const double* re = nullptr;
  const double* im = nullptr;
  if (resp->isComplex) {
    const auto* split = static_cast<const mat_complex_split_t*>(resp->data);
    re = static_cast<const double*>(split->Re);
    im = static_cast<const double*>(split->Im);
    if (re == nullptr || im == nullptr) r.Fail("ResponseData has no readable data");
  } else {
    re = static_cast<const double*>(resp->data);
  }

  // The optional variables.
  const std::string unit = r.OptionalText("FrequencyUnit").value_or("Hz");
  const std::string time_unit = r.OptionalText("TimeUnit").value_or("");
  const lti::FrequencyGrid grid = GridFromUnit(r, f, unit, time_unit);

  FrfMatrix out;
  out.outputs.resize(p);
  out.inputs.resize(m);
  struct Side {
    std::vector<ChannelInfo>* channels;
    const char* prefix;  // Input / Output
    const char* per;
    const char* default_name;
  };
  for (const Side& s :
       {Side{&out.inputs, "Input", "input", "u"}, Side{&out.outputs, "Output", "output", "y"}}) {
    const size_t count = s.channels->size();
    const std::string pre = s.prefix;
    const auto names = r.OptionalTexts(pre + "Name", count, s.per);
    const auto units = r.OptionalTexts(pre + "Unit", count, s.per);
    const auto nodes = r.OptionalInts(pre + "Node", count, INT_MIN, INT_MAX, s.per);
    const auto dirs = r.OptionalInts(pre + "Direction", count, -6, 6, s.per);
    for (size_t c = 0; c < count; ++c) {
      ChannelInfo& ch = (*s.channels)[c];
      ch.name =
          names && !(*names)[c].empty() ? (*names)[c] : fmt::format("{}{}", s.default_name, c + 1);
      if (units) ch.unit = (*units)[c];
      if (nodes) ch.node = (*nodes)[c];
      if (dirs) ch.direction = (*dirs)[c];
    }
  }
  if (const auto type = r.OptionalText("FunctionType")) {
    try {
      // Shown() leaves every valid name as it is and keeps the message short otherwise.
      out.function = FunctionTypeFromString(Shown(*type));
    } catch (const std::invalid_argument& e) {
      r.Fail(fmt::format("FunctionType: {}", e.what()));
    }
  }

  std::vector<std::string> in_names, out_names;
  for (const auto& c : out.inputs) in_names.push_back(c.name);
  for (const auto& c : out.outputs) out_names.push_back(c.name);
  out.response = lti::FrequencyResponse(grid, static_cast<int>(p), static_cast<int>(m),
                                        std::move(in_names), std::move(out_names));
  // MATLAB's column-major p×m×F order is FrequencyResponse's storage order (header).
  for (size_t k = 0; k < F; ++k) {
    for (size_t j = 0; j < m; ++j) {
      for (size_t i = 0; i < p; ++i) {
        const size_t e = i + p * j + p * m * k;
        const double a = re[e], b = im ? im[e] : 0.0;
        if (!std::isfinite(a) || !std::isfinite(b)) {
          r.Fail(fmt::format("ResponseData({},{},{}) must be finite; got {}{:+}i", i + 1, j + 1,
                             k + 1, a, b));
        }
        out.response(static_cast<int>(k), static_cast<int>(i), static_cast<int>(j)) = {a, b};
      }
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Writing.

// A fixed header text (matio's default has the date) makes the output reproducible. It starts
// as MATLAB's own does.
constexpr const char* kHeader =
    "MATLAB 5.0 MAT-file, Platform: metabeam, Created by: metabeam WriteFrfMat (frd layout)";
constexpr const char* kArraysHeader =
    "MATLAB 5.0 MAT-file, Platform: metabeam, Created by: metabeam WriteMatArrays";

class Writer {
 public:
  Writer(mat_t* mat, const std::string& path) : mat_(mat), path_(path) {}

  void Put(MatVar v, const char* name) {
    if (v == nullptr || Mat_VarWrite(mat_, v.get(), MAT_COMPRESSION_NONE) != 0) {
      throw std::runtime_error(
          fmt::format("WriteFrfMat(): matio failed to write variable '{}' "
                      "(file {}){}.",
                      name, path_, MatioSays()));
    }
  }

  static MatVar Doubles(const char* name, size_t rows, size_t cols, const double* data) {
    size_t dims[2] = {rows, cols};
    return MatVar(
        Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, const_cast<double*>(data), 0));
  }

  static MatVar Text(const char* name, const std::string& s) {
    std::vector<uint16_t> units = Utf8ToUtf16(s);
    size_t dims[2] = {units.empty() ? 0u : 1u, units.size()};
    return MatVar(Mat_VarCreate(name, MAT_C_CHAR, MAT_T_UINT16, 2, dims,
                                units.empty() ? nullptr : units.data(), 0));
  }

  // A column cell array of char rows, as MATLAB's InputName.
  static MatVar Texts(const char* name, const std::vector<std::string>& texts) {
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

 private:
  mat_t* mat_;
  const std::string& path_;
};

void WriteVariables(const FrfMatrix& m, mat_t* mat, const std::string& path) {
  Writer w(mat, path);
  const auto& G = m.response;
  const auto p = static_cast<size_t>(G.num_outputs()), nm = static_cast<size_t>(G.num_inputs()),
             F = static_cast<size_t>(G.num_frequencies());
  const Eigen::VectorXd hz = G.grid().hz();
  w.Put(Writer::Doubles("Frequency", F, 1, hz.data()), "Frequency");

  // FrequencyResponse::data() is already in MATLAB's column-major p×m×F order.
  std::vector<double> re(p * nm * F), im(p * nm * F);
  for (size_t e = 0; e < re.size(); ++e) {
    re[e] = G.data()[e].real();
    im[e] = G.data()[e].imag();
  }
  mat_complex_split_t split{re.data(), im.data()};
  size_t dims[3] = {p, nm, F};
  w.Put(MatVar(Mat_VarCreate("ResponseData", MAT_C_DOUBLE, MAT_T_DOUBLE, 3, dims, &split,
                             MAT_F_COMPLEX)),
        "ResponseData");
  w.Put(Writer::Text("FrequencyUnit", "Hz"), "FrequencyUnit");

  for (const auto* side : {&m.inputs, &m.outputs}) {
    const bool in = side == &m.inputs;
    std::vector<std::string> names, units;
    std::vector<double> nodes, dirs;
    for (const auto& c : *side) {
      names.push_back(c.name);
      units.push_back(c.unit);
      nodes.push_back(c.node);
      dirs.push_back(c.direction);
    }
    const char* name_var = in ? "InputName" : "OutputName";
    const char* unit_var = in ? "InputUnit" : "OutputUnit";
    const char* node_var = in ? "InputNode" : "OutputNode";
    const char* dir_var = in ? "InputDirection" : "OutputDirection";
    w.Put(Writer::Texts(name_var, names), name_var);
    w.Put(Writer::Texts(unit_var, units), unit_var);
    w.Put(Writer::Doubles(node_var, nodes.size(), 1, nodes.data()), node_var);
    w.Put(Writer::Doubles(dir_var, dirs.size(), 1, dirs.data()), dir_var);
  }
  w.Put(Writer::Text("FunctionType", ToString(m.function)), "FunctionType");
}

// Writes a MAT v5 file through `write` (which puts the variables) to a temporary name and
// renames it: a failure leaves no file behind. `who` names the caller in messages.
void WriteMatAtomically(const std::string& path, const char* who, const char* header,
                        const std::function<void(mat_t*)>& write) {
  InstallMatioLog();
  const std::string tmp = fmt::format("{}.tmp-{}", path, ::getpid());
  errno = 0;
  MatFile mat(Mat_CreateVer(tmp.c_str(), header, MAT_FT_MAT5));
  if (!mat) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw std::invalid_argument(fmt::format("{}: cannot write '{}': {}{}.", who, path,
                                            err ? std::strerror(err) : "cannot create the file",
                                            MatioSays()));
  }
  try {
    write(mat.get());
  } catch (...) {
    mat.reset();
    std::remove(tmp.c_str());
    throw;
  }
  if (Mat_Close(mat.release()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error(
        fmt::format("{}: cannot write '{}': closing the file failed{}.", who, path, MatioSays()));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    std::remove(tmp.c_str());
    throw std::invalid_argument(fmt::format("{}: cannot write '{}': {}.", who, path, reason));
  }
}

}  // namespace

FrfMatrix ReadFrfMat(const std::string& path) {
  Reader r(path);
  return ReadWith(r);
}

void WriteFrfMat(const FrfMatrix& m, const std::string& path) {
  try {
    m.Validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("WriteFrfMat(): {} (file {})", e.what(), path));
  }
  const auto& G = m.response;
  if (G.num_outputs() == 0 || G.num_inputs() == 0 || G.num_frequencies() == 0) {
    throw std::invalid_argument(fmt::format(
        "WriteFrfMat(): the matrix must have at least one output, input and frequency; got "
        "{}×{}×{} (file {}).",
        G.num_outputs(), G.num_inputs(), G.num_frequencies(), path));
  }
  WriteMatAtomically(path, "WriteFrfMat()", kHeader,
                     [&](mat_t* mat) { WriteVariables(m, mat, path); });
}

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
  WriteMatAtomically(path, "WriteMatArrays()", kArraysHeader, [&](mat_t* mat) {
    Writer w(mat, path);
    for (const MatArray& a : arrays) {
      if (!a.text.empty()) {
        w.Put(Writer::Text(a.name.c_str(), a.text), a.name.c_str());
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

std::string DescribeFrfMat(const std::string& path) {
  std::string out;
  Reader r(path);
  out += fmt::format("{}: MAT {} file\n", path, r.version() == MatVersion::kV5 ? "v5" : "v7.3");
  const auto& vars = r.infos();
  out += fmt::format("{} variable{}:\n", vars.size(), vars.size() == 1 ? "" : "s");
  for (const auto& v : vars) {
    out += fmt::format("  {:<16} {}{}\n", v->name ? v->name : "(unnamed)", Describe(*v),
                       v->compression == MAT_COMPRESSION_ZLIB ? " (compressed)" : "");
  }
  try {
    const FrfMatrix m = ReadWith(r);
    const Eigen::VectorXd hz = m.response.grid().hz();
    out += fmt::format(
        "understood as: {} FRF matrix, {} output{} × {} input{} at {} frequenc{} from {} Hz to "
        "{} Hz\n",
        ToString(m.function), m.outputs.size(), m.outputs.size() == 1 ? "" : "s", m.inputs.size(),
        m.inputs.size() == 1 ? "" : "s", hz.size(), hz.size() == 1 ? "y" : "ies", hz(0),
        hz(hz.size() - 1));
    for (const auto* side : {&m.outputs, &m.inputs}) {
      const bool is_out = side == &m.outputs;
      int index = 0;
      for (const auto& c : *side) {
        out +=
            fmt::format("  {} {}: {} (node {}, direction {}, unit '{}')\n",
                        is_out ? "output" : "input", ++index, c.name, c.node, c.direction, c.unit);
      }
    }
  } catch (const std::invalid_argument& e) {
    out += fmt::format("not readable as an FRF matrix: {}\n", e.what());
  }
  return out;
}

}  // namespace metabeam::io
