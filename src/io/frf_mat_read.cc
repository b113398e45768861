// Reading FRF matrices from MAT files (metabeam/io/frf_mat.h): the file is checked first
// (mat5_check.h), then its variables are read through matio with their sizes bounded by what
// the file can hold.

#include <fmt/format.h>
#include <matio.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstring>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/internal/isolated.h"
#include "io/internal/mat5_check.h"
#include "io/internal/mat_handle.h"
#include "io/internal/text.h"
#include "metabeam/io/frf_mat.h"
#include "metabeam/io/input.h"
#include "metabeam/lti/frequency_grid.h"

namespace metabeam::io {
namespace {

using internal::Describe;
using internal::Dims;
using internal::FileFacts;
using internal::MatFile;
using internal::MatVar;
using internal::MatVersion;
using internal::NumElements;
using internal::NumElementsOrZero;
using internal::Printable;
using internal::Shown;

MatFile OpenChecked(const std::string& path, FileFacts* facts) {
  *facts = internal::CheckMatFile(path);
  if (facts->version == MatVersion::kV73) internal::CheckHdf5Part(path, facts->max_variable_bytes);
  internal::InstallMatioLog();
  mat_t* mat = Mat_Open(path.c_str(), MAT_ACC_RDONLY);
  if (mat == nullptr) {
    throw std::invalid_argument(Printable(fmt::format(
        "ReadFrfMat(): matio cannot open '{}'{}{}.", path,
        facts->version == MatVersion::kV73 ? " as a MAT v7.3 (HDF5) file; this needs a matio built "
                                             "with HDF5 support"
                                           : "",
        internal::MatioSays())));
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
  if (!numel || depth > internal::kMaxNesting) return SIZE_MAX;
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
    internal::ClearMatioLog();
    MatVar v(ReadsData(info->class_type) ? Mat_VarRead(file_.get(), name.c_str())
                                         : Mat_VarReadInfo(file_.get(), name.c_str()));
    if (v == nullptr) {
      Fail(fmt::format("variable '{}' cannot be read; the file is corrupted{}", name,
                       internal::MatioSays()));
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
        return internal::Utf16ToUtf8(static_cast<const uint16_t*>(v.data), count);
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

}  // namespace

namespace internal {

FrfMatrix ReadFrfMatInProcess(const std::string& path) {
  Reader r(path);
  return ReadWith(r);
}

std::string DescribeFrfMatInProcess(const std::string& path) {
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

}  // namespace internal

namespace {

// The bytes of a matrix, as the child that read it sends them to the parent: the grid, the
// response, the channels and the function type, in native byte order.
class Encoder {
 public:
  void Size(size_t v) { Raw(&v, sizeof v); }
  void Int(int v) { Raw(&v, sizeof v); }
  void Double(double v) { Raw(&v, sizeof v); }
  void Text(const std::string& s) {
    Size(s.size());
    bytes_ += s;
  }
  std::string Take() { return std::move(bytes_); }

 private:
  void Raw(const void* p, size_t n) { bytes_.append(static_cast<const char*>(p), n); }
  std::string bytes_;
};

class Decoder {
 public:
  explicit Decoder(const std::string& bytes) : bytes_(bytes) {}
  size_t Size() { return Raw<size_t>(); }
  int Int() { return Raw<int>(); }
  double Double() { return Raw<double>(); }
  std::string Text() {
    const size_t n = Size();
    Need(n);
    std::string s = bytes_.substr(at_, n);
    at_ += n;
    return s;
  }
  bool AtEnd() const { return at_ == bytes_.size(); }

 private:
  template <typename T>
  T Raw() {
    Need(sizeof(T));
    T v;
    std::memcpy(&v, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  void Need(size_t n) const {
    if (n > bytes_.size() - at_) {
      throw std::runtime_error("ReadFrfMat(): the reading process returned a truncated matrix.");
    }
  }
  const std::string& bytes_;
  size_t at_ = 0;
};

std::string EncodeMatrix(const FrfMatrix& m) {
  Encoder e;
  const lti::FrequencyResponse& r = m.response;
  const Eigen::VectorXd& omega = r.grid().omega();
  e.Size(static_cast<size_t>(omega.size()));
  for (Eigen::Index k = 0; k < omega.size(); ++k) e.Double(omega[k]);
  e.Size(static_cast<size_t>(r.num_outputs()));
  e.Size(static_cast<size_t>(r.num_inputs()));
  for (int k = 0; k < r.num_frequencies(); ++k) {
    for (int j = 0; j < r.num_inputs(); ++j) {
      for (int i = 0; i < r.num_outputs(); ++i) {
        e.Double(r(k, i, j).real());
        e.Double(r(k, i, j).imag());
      }
    }
  }
  for (const auto* side : {&m.outputs, &m.inputs}) {
    for (const ChannelInfo& c : *side) {
      e.Text(c.name);
      e.Text(c.unit);
      e.Int(c.node);
      e.Int(c.direction);
    }
  }
  e.Text(lti::ToString(m.function));
  return e.Take();
}

FrfMatrix DecodeMatrix(const std::string& bytes) {
  Decoder d(bytes);
  const size_t F = d.Size();
  if (F > bytes.size() / sizeof(double)) {
    throw std::runtime_error("ReadFrfMat(): the reading process returned a truncated matrix.");
  }
  Eigen::VectorXd omega(static_cast<Eigen::Index>(F));
  for (size_t k = 0; k < F; ++k) omega[static_cast<Eigen::Index>(k)] = d.Double();
  const size_t p = d.Size(), m = d.Size();
  if (p == 0 || m == 0 || p > bytes.size() || m > bytes.size() ||
      p * m > bytes.size() / (2 * sizeof(double)) / std::max<size_t>(F, 1)) {
    throw std::runtime_error("ReadFrfMat(): the reading process returned a truncated matrix.");
  }
  std::vector<std::complex<double>> values(p * m * F);
  for (auto& v : values) {
    const double re = d.Double();
    v = {re, d.Double()};
  }
  FrfMatrix out;
  out.outputs.resize(p);
  out.inputs.resize(m);
  for (auto* side : {&out.outputs, &out.inputs}) {
    for (ChannelInfo& c : *side) {
      c.name = d.Text();
      c.unit = d.Text();
      c.node = d.Int();
      c.direction = d.Int();
    }
  }
  out.function = lti::FunctionTypeFromString(d.Text());
  if (!d.AtEnd()) {
    throw std::runtime_error("ReadFrfMat(): the reading process returned more than a matrix.");
  }
  std::vector<std::string> in_names, out_names;
  for (const auto& c : out.inputs) in_names.push_back(c.name);
  for (const auto& c : out.outputs) out_names.push_back(c.name);
  out.response =
      lti::FrequencyResponse(lti::FrequencyGrid(std::move(omega)), static_cast<int>(p),
                             static_cast<int>(m), std::move(in_names), std::move(out_names));
  size_t e = 0;
  for (size_t k = 0; k < F; ++k) {
    for (size_t j = 0; j < m; ++j) {
      for (size_t i = 0; i < p; ++i) {
        out.response(static_cast<int>(k), static_cast<int>(i), static_cast<int>(j)) = values[e++];
      }
    }
  }
  return out;
}

// MAT v7.3 files are HDF5 files, and HDF5 1.10 is not safe on corrupted ones: fuzzing found
// reads past the end of its buffers in its attribute decoder, and allocations sized from
// unchecked header fields. The file is therefore read in a child process; a crash or a hang
// there becomes a message about the file, and the parent never runs HDF5 on it.
constexpr std::chrono::seconds kV73ReadLimit{120};

std::string InChild(const std::string& path, const std::function<std::string()>& work) {
  try {
    return internal::RunIsolated(work, kV73ReadLimit, kMaxFrfFileBytes * 4);
  } catch (const internal::IsolatedFailure& f) {
    using Kind = internal::IsolatedFailure::Kind;
    switch (f.kind) {
      case Kind::kRefused:
        throw std::invalid_argument(f.message);
      case Kind::kFailed:
        throw std::runtime_error(f.message);
      case Kind::kCrashed:
        throw std::invalid_argument(Printable(fmt::format(
            "ReadFrfMat(): the HDF5 part of the MAT v7.3 file '{}' is corrupted: the process "
            "reading it with HDF5 died ({}). Save the data again (e.g. MATLAB's save -v7), or "
            "check the file with h5dump.",
            path, f.signal != 0 ? internal::SignalName(f.signal) : f.message)));
      case Kind::kTimedOut:
        throw std::invalid_argument(Printable(fmt::format(
            "ReadFrfMat(): the HDF5 part of the MAT v7.3 file '{}' could not be read within {} s; "
            "the file is corrupted or far larger than an FRF matrix.",
            path, kV73ReadLimit.count())));
      case Kind::kNoProcess:
        break;
    }
    throw std::runtime_error(fmt::format(
        "ReadFrfMat(): cannot start the process that reads the MAT v7.3 file '{}' ({}).", path,
        f.message));
  }
}

}  // namespace

FrfMatrix ReadFrfMat(const std::string& path) {
  if (internal::CheckMatFile(path).version == MatVersion::kV73) {
    return DecodeMatrix(
        InChild(path, [&] { return EncodeMatrix(internal::ReadFrfMatInProcess(path)); }));
  }
  return internal::ReadFrfMatInProcess(path);
}

std::string DescribeFrfMat(const std::string& path) {
  if (internal::CheckMatFile(path).version == MatVersion::kV73) {
    return InChild(path, [&] { return internal::DescribeFrfMatInProcess(path); });
  }
  return internal::DescribeFrfMatInProcess(path);
}

}  // namespace metabeam::io
