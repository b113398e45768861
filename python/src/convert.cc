#include "convert.h"

namespace metabeam::python {
namespace {

// Project.from_dict: a dict shaped as the project file into TOML. Nesting deeper than this is
// no project file (it has tables of values and arrays of them), and a value that contains
// itself would never end.
constexpr int kMaxTomlDepth = 16;

toml::array TomlArray(const py::handle& list, const std::string& key, int depth);

// A TOML value of a Python (or numpy) scalar, list, tuple, array or dict; `key` names it in
// errors.
template <typename Sink>
void TomlValue(const py::handle& in, const std::string& key, int depth, Sink&& sink) {
  if (depth > kMaxTomlDepth) {
    throw std::invalid_argument(key + ": nested deeper than " + std::to_string(kMaxTomlDepth) +
                                " levels (a value that contains itself?).");
  }
  py::object v = py::reinterpret_borrow<py::object>(in);
  // numpy values become Python ones: scalars by item(), arrays by tolist().
  if (py::isinstance<py::array>(v)) {
    v = v.attr("tolist")();
  } else if (py::hasattr(v, "dtype") && py::hasattr(v, "item")) {
    v = v.attr("item")();
  }
  if (py::isinstance<py::bool_>(v)) {
    sink(v.cast<bool>());
  } else if (py::isinstance<py::int_>(v)) {
    int overflow = 0;
    const long long x = PyLong_AsLongLongAndOverflow(v.ptr(), &overflow);
    if (overflow != 0) {
      throw std::invalid_argument(key + ": an integer beyond 64 bits; got " + Repr(v) + ".");
    }
    sink(static_cast<int64_t>(x));
  } else if (py::isinstance<py::float_>(v)) {
    sink(v.cast<double>());
  } else if (py::isinstance<py::str>(v)) {
    Py_ssize_t size = 0;
    const char* utf8 = PyUnicode_AsUTF8AndSize(v.ptr(), &size);
    if (utf8 == nullptr) {
      PyErr_Clear();
      throw std::invalid_argument(key + ": a string that is not valid Unicode; got " + Repr(v) +
                                  ".");
    }
    sink(std::string(utf8, static_cast<size_t>(size)));
  } else if (py::isinstance<py::dict>(v)) {
    sink(TomlTable(v.cast<py::dict>(), key, depth + 1));
  } else if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    sink(TomlArray(v, key, depth + 1));
  } else {
    throw std::invalid_argument(key +
                                ": a project value must be a bool, number, string, list "
                                "or dict; got " +
                                Repr(v) + ".");
  }
}

}  // namespace

toml::table TomlTable(const py::dict& d, const std::string& prefix, int depth) {
  toml::table t;
  for (const auto& [k, v] : d) {
    if (!py::isinstance<py::str>(k)) {
      throw std::invalid_argument("project keys must be strings; got " + Repr(k) +
                                  (prefix.empty() ? "" : " in " + prefix) + ".");
    }
    const std::string name = k.cast<std::string>();
    TomlValue(v, prefix.empty() ? name : prefix + "." + name, depth,
              [&](auto&& value) { t.insert(name, std::forward<decltype(value)>(value)); });
  }
  return t;
}

namespace {

toml::array TomlArray(const py::handle& list, const std::string& key, int depth) {
  toml::array a;
  int i = 0;
  for (const auto& item : py::iter(list)) {
    TomlValue(item, key + "[" + std::to_string(i++) + "]", depth,
              [&](auto&& value) { a.push_back(std::forward<decltype(value)>(value)); });
  }
  return a;
}

}  // namespace

std::string Repr(const py::handle& v) { return py::repr(v).cast<std::string>(); }

// A float64 array of `v`, refusing what would lose information or is not numeric: complex
// values (their imaginary part), strings, objects.
RealArray RealFrom(const py::object& v, const std::string& name) {
  const py::array a = py::array::ensure(v);
  if (!a)
    throw std::invalid_argument(name + " must be an array of real numbers; got " + Repr(v) + ".");
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u' && kind != 'b') {
    throw std::invalid_argument(
        name + " must hold real numbers; got dtype " + py::str(a.dtype()).cast<std::string>() +
        (kind == 'c' ? " (complex values would lose their imaginary part)" : "") + ".");
  }
  return a.cast<RealArray>();
}

// A complex128 array of `v`, refusing strings and objects.
ComplexInput ComplexFrom(const py::object& v, const std::string& name) {
  const py::array a = py::array::ensure(v);
  if (!a) throw std::invalid_argument(name + " must be an array of numbers; got " + Repr(v) + ".");
  const char kind = a.dtype().kind();
  if (kind != 'c' && kind != 'f' && kind != 'i' && kind != 'u') {
    throw std::invalid_argument(name + " must hold numbers; got dtype " +
                                py::str(a.dtype()).cast<std::string>() + ".");
  }
  return a.cast<ComplexInput>();
}

// A 1-D array of frequencies in Hz, checked in Hz: at least one, finite, >= 0.
lti::FrequencyGrid GridFrom(const py::object& v, const char* name) {
  const RealArray f = RealFrom(v, name);
  if (f.ndim() != 1)
    throw std::invalid_argument(std::string(name) + " must be a 1-D array of frequencies in Hz.");
  if (f.shape(0) < 1)
    throw std::invalid_argument(std::string(name) + " must hold at least one frequency.");
  Eigen::VectorXd hz(f.shape(0));
  for (py::ssize_t k = 0; k < f.shape(0); ++k) {
    hz(k) = f.at(k);
    if (!std::isfinite(hz(k)) || hz(k) < 0.0) {
      throw std::invalid_argument(std::string(name) + "[" + std::to_string(k) +
                                  "] must be a finite frequency >= 0 Hz; got " +
                                  py::repr(py::float_(hz(k))).cast<std::string>() + ".");
    }
  }
  return lti::FrequencyGrid::FromHz(hz);
}

// A real matrix (2-D) of `v`.
Eigen::MatrixXd MatrixFrom(const py::object& v, const std::string& name) {
  const RealArray a = RealFrom(v, name);
  if (a.ndim() != 2) {
    throw std::invalid_argument(name + " must be a 2-D array; got " + std::to_string(a.ndim()) +
                                " dimensions.");
  }
  Eigen::MatrixXd m(a.shape(0), a.shape(1));
  auto r = a.unchecked<2>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i)
    for (py::ssize_t j = 0; j < a.shape(1); ++j) m(i, j) = r(i, j);
  return m;
}

// An integer of `v` in [lo, hi] (bools and non-integral numbers refused).
int IntFrom(const py::handle& v, const std::string& name, long long lo, long long hi) {
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (py::isinstance<py::bool_>(v) || !py::hasattr(v, "__index__"))
    throw std::invalid_argument(name + " must be an integer in " + range + "; got " + Repr(v) +
                                ".");
  const py::int_ i = py::reinterpret_steal<py::int_>(PyNumber_Index(v.ptr()));
  int overflow = 0;
  const long long x = PyLong_AsLongLongAndOverflow(i.ptr(), &overflow);
  if (overflow != 0 || x < lo || x > hi)
    throw std::invalid_argument(name + " must be an integer in " + range + "; got " + Repr(v) +
                                ".");
  return static_cast<int>(x);
}

// A 1-based cell index in 1…n.
int CellIndex(const py::handle& v, const std::string& name, int n) {
  return IntFrom(v, name, 1, n);
}

// A list of 0-based channel indices (range-checked against the state space later).
std::vector<int> IndexList(const py::object& v, const std::string& name) {
  if (py::isinstance<py::str>(v) || !py::hasattr(v, "__iter__"))
    throw std::invalid_argument(name + " must be a sequence of 0-based indices; got " + Repr(v) +
                                ".");
  std::vector<int> out;
  int k = 0;
  for (const auto& item : v)
    out.push_back(IntFrom(item, name + "[" + std::to_string(k++) + "]", 0, 1 << 30));
  return out;
}

// A file system path of a str or os.PathLike.
std::string PathFrom(const py::object& v, const char* name) {
  if (!py::isinstance<py::str>(v) && !py::hasattr(v, "__fspath__"))
    throw std::invalid_argument(std::string(name) + " must be a str or os.PathLike; got " +
                                Repr(v) + ".");
  const py::object p = py::module_::import("os").attr("fspath")(v);
  if (!py::isinstance<py::str>(p))
    throw std::invalid_argument(std::string(name) + " must be a text path; got " + Repr(p) + ".");
  return p.cast<std::string>();
}

// F×p×m complex array of a frequency response, without a copy: the response is moved into
// the array's owner and viewed with its own strides (each frequency's block column-major).
ComplexArray ToArray(lti::FrequencyResponse G) {
  auto* owner = new lti::FrequencyResponse(std::move(G));
  py::capsule keep(owner, [](void* p) { delete static_cast<lti::FrequencyResponse*>(p); });
  const py::ssize_t F = owner->num_frequencies(), p = owner->num_outputs(), m = owner->num_inputs();
  const auto z = static_cast<py::ssize_t>(sizeof(std::complex<double>));
  std::complex<double>* data = F > 0 && p > 0 && m > 0 ? owner->Matrix(0).data() : nullptr;
  return ComplexArray({F, p, m}, {p * m * z, z, p * z}, data, keep);
}

// The state space of a model plant; ValueError naming the data for a measured one.
const lti::StateSpace& StateSpace(const control::LoopPlant& p) { return p.model().state_space(); }

// The grid asked for, or (None) a measured plant's own.
lti::FrequencyGrid PlantGrid(const control::LoopPlant& p, const py::object& f_hz) {
  if (f_hz.is_none()) {
    if (!p.measured()) {
      throw std::invalid_argument(
          "f_hz is needed for a state-space plant (a 1-D array of frequencies in Hz).");
    }
    return p.measured()->grid();
  }
  return GridFrom(f_hz, "f_hz");
}

// An FRF matrix from numpy arrays: f_hz (F,), H (F, p, m), with channel names (default
// "out1"…, "in1"…).
io::FrfMatrix FrfFrom(const py::object& f_hz, const py::object& H_in,
                      std::vector<std::string> outputs, std::vector<std::string> inputs) {
  const lti::FrequencyGrid grid = GridFrom(f_hz, "f_hz");
  const ComplexInput H = ComplexFrom(H_in, "H");
  if (H.ndim() != 3 || H.shape(0) != grid.size()) {
    throw std::invalid_argument(
        "H must be a complex array (F, p, m) with F = len(f_hz) = " + std::to_string(grid.size()) +
        "; got " + std::to_string(H.ndim()) + " dimensions" +
        (H.ndim() > 0 ? " and F = " + std::to_string(H.shape(0)) : "") + ".");
  }
  constexpr py::ssize_t kMaxChannels = 1 << 16;
  if (H.shape(1) < 1 || H.shape(2) < 1 || H.shape(1) > kMaxChannels || H.shape(2) > kMaxChannels) {
    throw std::invalid_argument("H must have 1…" + std::to_string(kMaxChannels) +
                                " outputs and inputs; got " + std::to_string(H.shape(1)) + " × " +
                                std::to_string(H.shape(2)) + ".");
  }
  const int p = static_cast<int>(H.shape(1)), q = static_cast<int>(H.shape(2));
  io::FrfMatrix f;
  f.response = lti::FrequencyResponse(grid, p, q, std::move(inputs), std::move(outputs));
  auto r = H.unchecked<3>();
  for (int k = 0; k < grid.size(); ++k)
    for (int i = 0; i < p; ++i)
      for (int j = 0; j < q; ++j) f.response(k, i, j) = r(k, i, j);
  for (const auto& name : f.response.output_names()) f.outputs.push_back({name});
  for (const auto& name : f.response.input_names()) f.inputs.push_back({name});
  f.Validate();
  return f;
}

// A scalar or one value per cell into the spec's scalar and list fields.
void ScalarOrList(const py::object& v, const char* name, double* scalar,
                  std::vector<double>* list) {
  if (v.is_none()) return;
  const py::array a = py::array::ensure(v);
  const bool text = py::isinstance<py::str>(v) || py::isinstance<py::bytes>(v);
  if (!text && a && a.ndim() <= 1) {
    const char kind = a.dtype().kind();
    if (kind == 'f' || kind == 'i' || kind == 'u') {
      const RealArray x = a.cast<RealArray>();
      if (x.ndim() == 0) {  // a Python or numpy scalar
        *scalar = x.at();
      } else {
        list->assign(x.data(), x.data() + x.shape(0));
      }
      return;
    }
  }
  throw std::invalid_argument(std::string(name) +
                              " must be a number or a sequence of numbers, one per cell; got " +
                              Repr(v) + ".");
}

// The memory budget of a call (METABEAM_MAX_MEMORY or half the physical memory), checked
// before the work as the command line checks its own.
study::ResourceBudget Budget() {
  study::ResourceBudget b = study::EnvironmentBudget();
  b.raise_with = "METABEAM_MAX_MEMORY=SIZE in the environment";
  return b;
}
void CheckResources(const study::ResourceEstimate& estimate) {
  study::CheckBudget(estimate, Budget());
}
study::ModelSize ProjectSize(const io::Project& project) {
  const study::ResourceBudget budget = Budget();
  return study::SizeOfProjectPlant(project, &budget);
}
// A loop on `grid`: G, the engine's cache and the outputs.
void CheckLoopResources(const control::LoopPlant& plant, const lti::FrequencyGrid& grid,
                        bool kept) {
  const study::ModelSize size = study::SizeOfLoopPlant(plant, "the plant");
  const std::string driver = "f_hz (" + std::to_string(grid.size()) + " frequencies)";
  CheckResources(kept ? study::EstimateKeptLoop(size, grid.size(), driver)
                      : study::EstimateTransmissibility(size, grid.size(), driver));
}

// A bank given by its own values alone: gains and signs explicit (scalars or per cell), n the
// length of the lists (1 if none).
control::ControllerBank ExplicitBank(const control::ResonantBankSpec& s) {
  if (!s.gain && s.gains.empty()) {
    throw std::invalid_argument(
        "the bank's gains are a fraction of each cell's quasi-static limit: give gain= (V/V) or "
        "a plant.");
  }
  if (!s.sign && s.signs.empty()) {
    throw std::invalid_argument(
        "the bank's signs follow the sign rule (sign=\"auto\"): give sign= (+1 or -1) or a "
        "plant.");
  }
  size_t n = 0;
  for (const std::vector<double>* list : {&s.gains, &s.signs, &s.zetas, &s.fcs_hz}) {
    if (list->empty()) continue;
    if (n != 0 && list->size() != n) {
      throw std::invalid_argument("the per-cell lists must have the same length; got " +
                                  std::to_string(n) + " and " + std::to_string(list->size()) + ".");
    }
    n = list->size();
  }
  n = std::max<size_t>(n, 1);
  auto at = [](const std::vector<double>& list, double scalar, size_t i) {
    return list.empty() ? scalar : list[i];
  };
  std::vector<control::ResonantLowPass> laws;
  for (size_t i = 0; i < n; ++i) {
    control::ResonantLowPass law{at(s.signs, s.sign.value_or(0.0), i),
                                 at(s.gains, s.gain.value_or(0.0), i), at(s.zetas, s.zeta, i),
                                 lti::kTwoPi * at(s.fcs_hz, s.fc_hz, i)};
    law.Validate();
    laws.push_back(law);
  }
  return control::ControllerBank::PerCell(std::move(laws));
}

// The bank for `plant`: a ControllerBank as it is, or a ResonantBank resolved for the plant.
control::ControllerBank BankFor(const control::LoopPlant& plant, const py::object& bank) {
  if (py::isinstance<control::ControllerBank>(bank)) return bank.cast<control::ControllerBank>();
  if (py::isinstance<control::ResonantBankSpec>(bank))
    return control::MakeResonantBank(plant, bank.cast<control::ResonantBankSpec>());
  throw std::invalid_argument("bank must be a metabeam.ResonantBank or a ControllerBank.");
}

}  // namespace metabeam::python
