#include "io/internal/mat5_check.h"

#include <fmt/format.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <iterator>
#include <stdexcept>
#include <string>
#include <utility>

#include "io/internal/text.h"
#include "metabeam/io/input.h"

namespace metabeam::io::internal {
namespace {

constexpr size_t kHeaderBytes = 128;
constexpr uint32_t kMiInt8 = 1, kMiUint8 = 2, kMiInt16 = 3, kMiUint16 = 4, kMiInt32 = 5,
                   kMiUint32 = 6, kMiSingle = 7, kMiDouble = 9, kMiInt64 = 12, kMiUint64 = 13,
                   kMiMatrix = 14, kMiCompressed = 15, kMiUtf8 = 16, kMiUtf16 = 17, kMiUtf32 = 18;
constexpr uint32_t kClassCell = 1, kClassStruct = 2, kClassObject = 3, kClassChar = 4,
                   kClassSparse = 5, kClassDouble = 6, kClassUint64 = 15;
constexpr uint32_t kFlagComplex = 0x0800;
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

}  // namespace

FileFacts CheckMatFile(const std::string& path) {
  // matio then reads the file by path; it is checked here first (a regular file, capped).
  std::string bytes;
  try {
    bytes = ReadFile(path, kMaxFrfFileBytes);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("ReadFrfMat(): {}", e.what()));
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

}  // namespace metabeam::io::internal
