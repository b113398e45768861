// The compiled part of the Python package `metabeam` (docs/python.md): the library's plants,
// controllers and closed loops with numpy arrays in and out. Every long computation releases
// the GIL; bad input raises ValueError with the library's message, a failed computation
// metabeam.ComputationError.

#include <pybind11/complex.h>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cctype>
#include <complex>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/analysis/closed_loop_engine.h"
#include "metabeam/beam/twin.h"
#include "metabeam/control/resonant_bank.h"
#include "metabeam/control/stability.h"
#include "metabeam/io/frf_file.h"
#include "metabeam/io/plant_json.h"
#include "metabeam/io/project.h"
#include "metabeam/io/project_text.h"
#include "metabeam/lti/eigenvalues.h"
#include "metabeam/lti/frequency_grid.h"
#include "metabeam/lti/plant.h"
#include "metabeam/report/report.h"
#include "metabeam/study/budget.h"
#include "metabeam/study/design.h"
#include "metabeam/study/identify.h"
#include "metabeam/study/loop.h"
#include "metabeam/study/project_plant.h"
#include "metabeam/study/run.h"
#include "metabeam/study/simulate.h"

namespace py = pybind11;
using namespace metabeam;

namespace {

using ComplexArray = py::array_t<std::complex<double>>;

using RealArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using ComplexInput = py::array_t<std::complex<double>, py::array::c_style | py::array::forcecast>;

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
std::string PathFrom(const py::object& v, const char* name = "path") {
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

// A plant's response on one grid with the engine's cached eigen-structure (ClosedLoop in
// Python).
struct ClosedLoop {
  ClosedLoop(control::LoopPlant p, analysis::ClosedLoopEngine e, Eigen::MatrixXcd o)
      : plant(std::move(p)), engine(std::move(e)), open(std::move(o)) {}
  control::LoopPlant plant;
  analysis::ClosedLoopEngine engine;
  Eigen::MatrixXcd open;
};

// Project.from_dict: a dict shaped as the project file into TOML. Nesting deeper than this is
// no project file (it has tables of values and arrays of them), and a value that contains
// itself would never end.
constexpr int kMaxTomlDepth = 16;

toml::array TomlArray(const py::handle& list, const std::string& key, int depth);
toml::table TomlTable(const py::dict& d, const std::string& prefix, int depth);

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

toml::array TomlArray(const py::handle& list, const std::string& key, int depth) {
  toml::array a;
  int i = 0;
  for (const auto& item : py::iter(list)) {
    TomlValue(item, key + "[" + std::to_string(i++) + "]", depth,
              [&](auto&& value) { a.push_back(std::forward<decltype(value)>(value)); });
  }
  return a;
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
void CheckLoopResources(const control::LoopPlant& plant, const lti::FrequencyGrid& grid) {
  CheckResources(
      study::EstimateTransmissibility(study::SizeOfLoopPlant(plant, "the plant"), grid.size(),
                                      "f_hz (" + std::to_string(grid.size()) + " frequencies)"));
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

}  // namespace

PYBIND11_MODULE(_metabeam, m) {
  m.doc() = "metabeam's C++ core (use the package `metabeam`).";
  m.attr("_DEFAULT_MAX_ORDER") = sysid::VectorFitOptions{}.max_order;
  m.attr("__version__") = METABEAM_VERSION;
  static py::exception<std::runtime_error> computation(m, "ComputationError", PyExc_RuntimeError);
  computation.attr("__doc__") =
      "A computation that failed on valid input (e.g. a singular closed loop, an unstable loop "
      "asked for its steady-state response). A RuntimeError.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const py::cast_error& e) {
      // A Python value that has no C++ counterpart (e.g. an object where a number belongs).
      PyErr_SetString(PyExc_TypeError, e.what());
    } catch (const py::builtin_exception& e) {
      e.set_error();  // pybind11's own (value_error, index_error, ...), with their types
    } catch (const std::invalid_argument& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const std::runtime_error& e) {
      computation(e.what());
    }
  });

  py::class_<control::LoopPlant>(
      m, "Plant",
      "The plant a loop is closed around: a state-space model (from arrays, a plant file, a "
      "project's twin or a fit) or a measured loop response on its own grid (Plant.from_frf). "
      "Cell i pairs an actuator input with its collocated sensor output.")
      .def(py::init([](const py::object& A, const py::object& B, const py::object& C,
                       const py::object& D, const py::object& actuators, const py::object& sensors,
                       std::vector<std::string> inputs, std::vector<std::string> outputs,
                       const py::object& disturbances, const py::object& performance) {
             lti::StateSpace ss(MatrixFrom(A, "A"), MatrixFrom(B, "B"), MatrixFrom(C, "C"),
                                MatrixFrom(D, "D"), std::move(inputs), std::move(outputs));
             return control::LoopPlant(lti::Plant(
                 std::move(ss),
                 lti::ChannelRoles{IndexList(actuators, "actuators"), IndexList(sensors, "sensors"),
                                   IndexList(disturbances, "disturbances"),
                                   IndexList(performance, "performance")}));
           }),
           py::arg("A"), py::arg("B"), py::arg("C"), py::arg("D"), py::kw_only(),
           py::arg("actuators"), py::arg("sensors"), py::arg("inputs") = std::vector<std::string>{},
           py::arg("outputs") = std::vector<std::string>{}, py::arg("disturbances") = py::list(),
           py::arg("performance") = py::list(),
           "A plant from its state space (A n_x×n_x, B n_x×m, C p×n_x, D p×m, float64): cell i "
           "is actuator input actuators[i] and sensor output sensors[i] (0-based indices).\n"
           "Raises ValueError for inconsistent shapes, indices out of range or values that are "
           "not finite.")
      .def_static(
          "_from_frf",
          [](const py::object& f_hz, const py::object& H, std::vector<std::string> outputs,
             std::vector<std::string> inputs, const std::string& model, const py::object& unstable,
             const std::string& source) {
            const int unstable_poles = IntFrom(unstable, "unstable_poles", 0, 1 << 20);
            io::FrfMatrix matrix = FrfFrom(f_hz, H, std::move(outputs), std::move(inputs));
            py::gil_scoped_release release;
            if (model == "none") {
              control::NyquistOptions options;
              options.open_loop_unstable_poles = unstable_poles;
              return study::MeasuredLoopFrom(std::move(matrix), source, options).plant;
            }
            if (model != "fit") {
              throw std::invalid_argument(
                  "model must be \"none\" (the measured response) or "
                  "\"fit\" (a vector-fitted state space); got \"" +
                  model + "\".");
            }
            study::CheckSquareLoop(matrix, source);
            return control::LoopPlant(
                study::IdentifyPlant(matrix, study::MeasuredPlantFitOptions()).plant);
          },
          py::arg("f_hz"), py::arg("H"), py::arg("outputs"), py::arg("inputs"), py::arg("model"),
          py::arg("unstable_poles"), py::arg("source"))
      .def_property_readonly("has_state_space", &control::LoopPlant::has_state_space,
                             "True for a state-space model, False for a measured response.")
      .def_property_readonly("source", &control::LoopPlant::source,
                             "Where a measured plant's data came from (empty for a model).")
      .def_property_readonly(
          "f_hz",
          [](const control::LoopPlant& p) -> py::object {
            if (!p.measured()) return py::none();
            return py::cast(Eigen::VectorXd(p.measured()->grid().hz()));
          },
          "A measured plant's own grid (Hz), on which alone it has values; None for a model.")
      .def(
          "poles",
          [](const control::LoopPlant& p) {
            const lti::Plant& model = p.model();
            py::gil_scoped_release release;
            return lti::Eigenvalues(model.state_space().A(), "Plant.poles()");
          },
          "The open-loop poles (eigenvalues of A), rad/s, a complex array.\n"
          "Raises ValueError for a measured plant (it has no model).")
      .def_property_readonly(
          "A", [](const control::LoopPlant& p) { return StateSpace(p).A(); },
          "the state matrix (n_x×n_x); ValueError for a measured plant.")
      .def_property_readonly(
          "B", [](const control::LoopPlant& p) { return StateSpace(p).B(); },
          "the input matrix (n_x×m); ValueError for a measured plant.")
      .def_property_readonly(
          "C", [](const control::LoopPlant& p) { return StateSpace(p).C(); },
          "the output matrix (p×n_x); ValueError for a measured plant.")
      .def_property_readonly(
          "D", [](const control::LoopPlant& p) { return StateSpace(p).D(); },
          "the feedthrough (p×m); ValueError for a measured plant.")
      .def_property_readonly(
          "inputs", [](const control::LoopPlant& p) { return StateSpace(p).input_names(); },
          "The state space's input names.")
      .def_property_readonly(
          "outputs", [](const control::LoopPlant& p) { return StateSpace(p).output_names(); },
          "The state space's output names.")
      .def_property_readonly(
          "actuators", [](const control::LoopPlant& p) { return p.model().roles().actuators; },
          "Each cell's actuator input (0-based), in cell order.")
      .def_property_readonly(
          "sensors", [](const control::LoopPlant& p) { return p.model().roles().sensors; },
          "Each cell's sensor output (0-based), in cell order.")
      .def_static(
          "load",
          [](const py::object& path) {
            const std::string file = PathFrom(path);
            py::gil_scoped_release release;
            return control::LoopPlant(io::ReadPlantJson(file));
          },
          py::arg("path"), "Reads a plant file (JSON, as `metabeam run` writes plant.json).")
      .def(
          "save",
          [](const control::LoopPlant& p, const py::object& path) {
            const std::string file = PathFrom(path);
            const lti::Plant& model = p.model();
            py::gil_scoped_release release;
            io::WritePlantJson(model, file);
          },
          py::arg("path"),
          "Writes the plant file (JSON), atomically. Raises ValueError for a measured plant.")
      .def_property_readonly("num_cells", &control::LoopPlant::num_cells,
                             "n, the number of cells (sensor–actuator pairs).")
      .def_property_readonly("qs_gain", &control::LoopPlant::QuasiStaticGains,
                             "Quasi-static collocated gains G_ii^qs (V/V), one per cell.")
      .def_property_readonly("qs_loop_gain", &control::LoopPlant::QuasiStaticLoopGain,
                             "The quasi-static loop gain G^qs (V/V), n×n.")
      .def(
          "frequency_response",
          [](const control::LoopPlant& p, const py::object& f_hz, bool full) {
            const lti::FrequencyGrid grid = PlantGrid(p, f_hz);
            lti::FrequencyResponse G;
            if (full) {
              const lti::Plant& model = p.model();
              CheckResources(study::EstimateFullResponse(
                  study::SizeOfPlant(model, "the plant"), grid.size(),
                  "f_hz (" + std::to_string(grid.size()) + " frequencies)"));
              py::gil_scoped_release release;
              G = model.FullResponse(grid);
            } else {
              CheckLoopResources(p, grid);
              py::gil_scoped_release release;
              G = p.LoopResponse(grid);
            }
            return ToArray(std::move(G));
          },
          py::arg("f_hz") = py::none(), py::kw_only(), py::arg("full") = false,
          "G(jω) as a complex array: the loop block (sensors × actuators, cell order), "
          "(F, n, n); with full=True every output × every input of the state space, (F, p, m), "
          "in the order of .outputs and .inputs (a model only). f_hz: 1-D float array in Hz "
          "(default and, for a measured plant, only: its own grid). Raises ValueError for a "
          "bad grid, ComputationError for a pole on it.");

  const auto law_field = [](double control::ResonantLowPass::*field, double scale) {
    return [field, scale](const control::ControllerBank& b) {
      Eigen::VectorXd v(b.size());
      for (int i = 0; i < b.size(); ++i) v(i) = b.laws()[static_cast<size_t>(i)].*field * scale;
      return v;
    };
  };
  py::class_<control::ControllerBank>(m, "ControllerBank",
                                      "Resolved controllers, one resonant low-pass per cell: "
                                      "C_i(s) = σ_i g_i ω_c² / (s² + 2 ζ ω_c s + ω_c²).")
      .def_property_readonly("num_cells", &control::ControllerBank::size)
      .def_property_readonly("gains", law_field(&control::ResonantLowPass::gain, 1.0), "g_i (V/V)")
      .def_property_readonly("signs", law_field(&control::ResonantLowPass::sign, 1.0), "σ_i")
      .def_property_readonly("zetas", law_field(&control::ResonantLowPass::zeta, 1.0), "ζ_i")
      .def_property_readonly(
          "fcs_hz", law_field(&control::ResonantLowPass::omega_c, 1.0 / lti::kTwoPi), "f_c,i (Hz)")
      .def_property_readonly("identical", &control::ControllerBank::IsIdentical,
                             "Whether every cell has the same law (the fast eigen route).")
      .def(
          "frequency_response",
          [](const control::ControllerBank& b, const py::object& f_hz) {
            return Eigen::MatrixXcd(b.Evaluate(GridFrom(f_hz, "f_hz")));
          },
          py::arg("f_hz"), "C_i(jω) per frequency and cell, a complex array (F, n).");

  py::class_<control::ResonantBankSpec>(
      m, "ResonantBank",
      "A bank of resonant low-pass controllers C_i(s) = σ_i g_i ω_c² / (s² + 2ζω_c s + "
      "ω_c²), one per cell, not yet resolved for a plant: gain (V/V), zeta, fc_hz (Hz) and "
      "sign as scalars or one value per cell; gain None takes gain_fraction of each cell's "
      "quasi-static limit 1/|G_ii^qs|, sign \"auto\" the rule σ_i = −sign(G_ii^qs).")
      .def(py::init([](const py::object& gain, const py::object& zeta, const py::object& fc_hz,
                       const py::object& sign, double gain_fraction) {
             control::ResonantBankSpec s;
             s.gain_fraction = gain_fraction;
             if (!gain.is_none()) {
               double g = 0.0;
               ScalarOrList(gain, "gain", &g, &s.gains);
               if (s.gains.empty()) s.gain = g;
             }
             ScalarOrList(zeta, "zeta", &s.zeta, &s.zetas);
             ScalarOrList(fc_hz, "fc_hz", &s.fc_hz, &s.fcs_hz);
             if (!(py::isinstance<py::str>(sign) && sign.cast<std::string>() == "auto")) {
               double g = 0.0;
               ScalarOrList(sign, "sign", &g, &s.signs);
               if (s.signs.empty()) s.sign = g;
             }
             s.Validate();
             return s;
           }),
           py::kw_only(), py::arg("gain") = py::none(), py::arg("zeta") = py::none(),
           py::arg("fc_hz") = py::none(), py::arg("sign") = "auto",
           py::arg("gain_fraction") = control::ResonantBankSpec{}.gain_fraction,
           "Resonant low-pass controllers: scalars or one value per cell. gain None: "
           "gain_fraction of each cell's quasi-static limit; sign \"auto\": the sign rule.")
      .def(
          "frequency_response",
          [](const control::ResonantBankSpec& s, const py::object& f_hz, const py::object& plant) {
            const lti::FrequencyGrid grid = GridFrom(f_hz, "f_hz");
            if (!plant.is_none())
              return Eigen::MatrixXcd(
                  control::MakeResonantBank(plant.cast<control::LoopPlant>(), s).Evaluate(grid));
            return Eigen::MatrixXcd(ExplicitBank(s).Evaluate(grid));
          },
          py::arg("f_hz"), py::arg("plant") = py::none(),
          "C_i(jω) per frequency and cell, a complex array (F, n). Without a plant the gains and "
          "signs must be given (not gain_fraction or \"auto\", which need G^qs); n is the "
          "length of the per-cell lists, or 1 when every value is a scalar.")
      .def(
          "for_plant",
          [](const control::ResonantBankSpec& s, const control::LoopPlant& p) {
            return control::MakeResonantBank(p, s);
          },
          py::arg("plant"), "The bank resolved for a plant (gains and signs per cell).")
      .def_property_readonly(
          "fc_hz",
          [](const control::ResonantBankSpec& s) {
            return s.fcs_hz.empty() ? py::cast(s.fc_hz) : py::cast(s.fcs_hz);
          },
          "f_c in Hz: the one value, or the list of one per cell.")
      .def_property_readonly(
          "zeta",
          [](const control::ResonantBankSpec& s) {
            return s.zetas.empty() ? py::cast(s.zeta) : py::cast(s.zetas);
          },
          "ζ: the one value, or the list of one per cell.")
      .def_property_readonly(
          "gain",
          [](const control::ResonantBankSpec& s) -> py::object {
            if (!s.gains.empty()) return py::cast(s.gains);
            return s.gain ? py::cast(*s.gain) : py::none();
          },
          "g in V/V: the one value, the list of one per cell, or None (gain_fraction of each "
          "cell's quasi-static limit).")
      .def_readonly("gain_fraction", &control::ResonantBankSpec::gain_fraction)
      .def_property_readonly(
          "sign",
          [](const control::ResonantBankSpec& s) -> py::object {
            if (!s.signs.empty()) return py::cast(s.signs);
            return s.sign ? py::cast(*s.sign) : py::str("auto");
          },
          "σ: the one value, the list of one per cell, or \"auto\" (σ_i = −sign(G_ii^qs)).")
      .def("__repr__", [](const control::ResonantBankSpec& s) {
        const py::object self = py::cast(s);
        return "metabeam.ResonantBank(gain=" + Repr(self.attr("gain")) +
               ", zeta=" + Repr(self.attr("zeta")) + ", fc_hz=" + Repr(self.attr("fc_hz")) +
               ", sign=" + Repr(self.attr("sign")) +
               (s.gain || !s.gains.empty()
                    ? ""
                    : ", gain_fraction=" + Repr(py::float_(s.gain_fraction))) +
               ")";
      });

  py::class_<io::Project>(
      m, "Project",
      "A project file (TOML, docs/project-file.md): Project.load(path), "
      "Project.from_dict(d), Project.from_text(text); plant(), bank(), run(out=DIR).")
      .def_static(
          "load",
          [](const py::object& path) {
            const std::string file = PathFrom(path);
            py::gil_scoped_release release;
            return io::ReadProject(file);
          },
          py::arg("path"), "Reads a project file (TOML, docs/project-file.md).")
      .def_static(
          "from_text",
          [](const std::string& text, const std::string& name) {
            return io::ParseProject(text, name);
          },
          py::arg("text"), py::arg("name") = "project.toml",
          "Parses a project file's text; `name` places relative paths and messages.")
      .def_static(
          "_from_toml_of",
          [](const py::dict& d, const std::string& name) {
            std::ostringstream text;
            text << TomlTable(d, "", 0);
            try {
              return io::ParseProject(text.str(), name);
            } catch (const std::invalid_argument& e) {
              // The reader places its messages at a line of the text written here, which
              // the caller never saw: "name:30: controller.zeta ..." → "name: controller.zeta
              // ...". The key is named in the message itself.
              std::string what = e.what();
              const std::string head = name + ":";
              if (what.rfind(head, 0) == 0) {
                size_t end = head.size();
                while (end < what.size() && std::isdigit(static_cast<unsigned char>(what[end])))
                  ++end;
                if (end > head.size() && end < what.size() && what[end] == ':')
                  what.erase(head.size(), end - head.size() + 1);
              }
              throw std::invalid_argument(what);
            }
          },
          py::arg("d"), py::arg("name"))
      .def(
          "text", [](const io::Project& p) { return io::ProjectText(p); },
          "The project file's text (TOML), every key written (what `metabeam` writes back).")
      .def_property_readonly("path", [](const io::Project& p) { return p.path; })
      .def(
          "plant",
          [](const io::Project& p) {
            py::gil_scoped_release release;
            return study::LoadProjectPlant(p).plant;
          },
          "The project's plant: the beam model's twin, the plant file, or the measured FRF "
          "([plant] frf; fitted with plant.model = \"fit\").")
      .def(
          "bank",
          [](const io::Project& p, const py::object& plant) {
            if (plant.is_none()) {
              py::gil_scoped_release release;
              return study::MakeProjectBank(p, study::LoadProjectPlant(p).plant);
            }
            return study::MakeProjectBank(p, plant.cast<control::LoopPlant>());
          },
          py::arg("plant") = py::none(),
          "The project's controllers ([controller]) resolved for `plant` (default: the "
          "project's plant), a ControllerBank.")
      .def(
          "_run",
          [](const io::Project& p, const std::string& out, bool experiment) {
            study::StudyOptions options;
            options.experiment = experiment;
            std::string summary;
            {
              py::gil_scoped_release release;
              if (!out.empty()) report::CheckReportDestination(out, {p.path}, {});
              const study::ModelSize size = ProjectSize(p);
              std::optional<study::ModelSize> experiment_size;
              if (options.experiment)
                experiment_size = p.beam ? ProjectSize(study::ExperimentProject(p)) : size;
              CheckResources(study::EstimateRun(p, size, experiment_size));
              const study::Study s = study::RunStudy(p, options);
              if (out.empty()) {
                summary = report::SummaryJson(s, report::BuildFigures(s)).dump();
              } else {
                summary = report::WriteReport(s, out, report::LoadPlotlyJs()).summary.dump();
              }
            }
            return summary;
          },
          py::arg("out"), py::arg("experiment"));

  py::class_<beam::Twin>(
      m, "Twin",
      "The finite-element digital twin of a project's beam model: modes, damping, slope "
      "differences across the cells, G^qs and the plant.")
      .def(py::init([](const io::Project& p) {
             if (!p.beam) {
               throw std::invalid_argument(p.path +
                                           ": the project has no beam model ([beam]); a Twin "
                                           "needs one.");
             }
             py::gil_scoped_release release;
             return *study::LoadProjectPlant(p).twin;
           }),
           py::arg("project"), "The beam model of a project with a [beam] section.")
      .def_readonly("frequencies_hz", &beam::Twin::frequencies_hz,
                    "Natural frequencies of the kept modes (Hz).")
      .def_readonly("damping", &beam::Twin::damping, "Their damping ratios.")
      .def_readonly("slope_difference", &beam::Twin::slope_difference,
                    "modes × cells: each mass-normalized mode's slope difference across each "
                    "cell's ceramic (rad/√kg).")
      .def_readonly("quasi_static_gain", &beam::Twin::quasi_static_gain,
                    "n×n quasi-static loop gain G^qs (V/V).")
      .def_readonly("node_x", &beam::Twin::node_x,
                    "The mesh's node positions along the beam from the clamp (m).")
      .def_readonly("mode_shapes", &beam::Twin::mode_shapes,
                    "nodes × modes: each mass-normalized mode's transverse displacement at each "
                    "node (m/√kg; 0 at the clamp).")
      .def_property_readonly(
          "plant", [](const beam::Twin& t) { return control::LoopPlant(t.plant); },
          "The twin's plant (a state-space model).")
      .def_readonly("notes", &beam::Twin::notes);

  m.def(
      "read_frf",
      [](const py::object& path) {
        const std::string file = PathFrom(path);
        std::vector<std::string> notes;
        std::optional<io::FrfMatrix> read;
        {
          py::gil_scoped_release release;
          read = io::ReadFrfFile(file, &notes);
        }
        io::FrfMatrix& f = *read;
        py::dict out;
        out["f_hz"] = Eigen::VectorXd(f.response.grid().hz());
        out["H"] = ToArray(std::move(f.response));
        py::list outputs, inputs;
        for (const auto& c : f.outputs) outputs.append(c.name);
        for (const auto& c : f.inputs) inputs.append(c.name);
        out["outputs"] = outputs;
        out["inputs"] = inputs;
        out["function"] = std::string(lti::ToString(f.function));
        if (f.coherence) out["coherence"] = ToArray(std::move(*f.coherence));
        out["notes"] = notes;
        return out;
      },
      py::arg("path"),
      "Reads an FRF file (UFF58 .uff/.unv, MATLAB .mat, .csv): a dict with f_hz (F,) in Hz, H "
      "complex (F, p, m) outputs × inputs, outputs and inputs (channel names), function "
      "(\"frf\", ...), coherence (F, p, m) if the file has it, and notes (what the reader "
      "assumed).\nRaises ValueError naming the file and the record for a file that is missing, "
      "unreadable or malformed.");
  m.def(
      "write_frf",
      [](const py::object& path, const py::object& f_hz, const py::object& H,
         std::vector<std::string> outputs, std::vector<std::string> inputs) {
        const std::string file = PathFrom(path);
        const io::FrfMatrix f = FrfFrom(f_hz, H, std::move(outputs), std::move(inputs));
        py::gil_scoped_release release;
        io::WriteFrfFile(f, file);
      },
      py::arg("path"), py::arg("f_hz"), py::arg("H"),
      py::arg("outputs") = std::vector<std::string>{},
      py::arg("inputs") = std::vector<std::string>{},
      "Writes an FRF file, atomically; the format follows the extension (.uff/.unv, .mat, "
      ".csv). f_hz: (F,) increasing frequencies in Hz; H: complex (F, p, m), outputs × inputs; "
      "outputs, inputs: channel names (default out1…, in1…).\n"
      "Raises ValueError for arrays of the wrong shape or dtype, values that are not finite, "
      "an unknown extension or a folder that cannot be written.");

  m.def(
      "_design",
      [](const io::Project& p, std::vector<double> targets_hz,
         std::optional<std::pair<double, double>> band_hz) {
        std::string out;
        {
          py::gil_scoped_release release;
          study::DesignOptions options;
          options.targets_hz = std::move(targets_hz);
          options.band_hz = band_hz;
          options.Validate();
          const size_t targets =
              options.targets_hz.empty() ? p.analysis.targets_hz.size() : options.targets_hz.size();
          CheckResources(
              study::EstimateDesign(p, ProjectSize(p), static_cast<double>(targets),
                                    "targets_hz (" + std::to_string(targets) + " values)"));
          const study::DesignSetup setup(p);
          nlohmann::json all = nlohmann::json::array();
          for (const study::TargetDesign& d : study::DesignTargets(setup, options))
            all.push_back(study::DesignJson(d, setup.signs));
          out = all.dump();
        }
        return out;
      },
      py::arg("project"), py::arg("targets_hz"), py::arg("band_hz"));

  m.def(
      "_sweep",
      [](const io::Project& p, std::vector<double> gains, std::vector<double> zetas,
         std::vector<double> fcs_hz) {
        study::SweepResult r;
        {
          py::gil_scoped_release release;
          study::SweepOptions options;
          options.gains = std::move(gains);
          options.zetas = std::move(zetas);
          options.fcs_hz = std::move(fcs_hz);
          const size_t targets =
              options.fcs_hz.empty() ? p.analysis.targets_hz.size() : options.fcs_hz.size();
          const size_t points = options.gains.size() * options.zetas.size() * targets;
          CheckResources(study::EstimateSweep(
              p, ProjectSize(p), static_cast<double>(options.gains.size()),
              static_cast<double>(options.zetas.size()), static_cast<double>(targets), false,
              "gains × zetas × fcs_hz (" + std::to_string(points) + " points)"));
          const study::DesignSetup setup(p);
          r = study::RunProjectSweep(setup, options);
        }
        const auto N = static_cast<Eigen::Index>(r.points.size());
        Eigen::VectorXd gain(N), zeta(N), fc(N), limit(N), margin(N), depth(N), mean(N), spill(N);
        Eigen::Matrix<bool, Eigen::Dynamic, 1> stable(N);
        const double nan = std::numeric_limits<double>::quiet_NaN();
        for (Eigen::Index k = 0; k < N; ++k) {
          const analysis::SweepPoint& q = r.points[static_cast<size_t>(k)];
          gain(k) = q.gain;
          zeta(k) = q.zeta;
          fc(k) = q.fc_hz;
          limit(k) = q.gain_limit;
          margin(k) = q.margin;
          stable(k) = q.result.stable;
          depth(k) = q.result.stable ? q.result.strain.depth_db : nan;
          mean(k) = spill(k) = nan;
          if (q.result.stable && static_cast<size_t>(r.preferred) < q.result.strain.bands.size()) {
            const analysis::Band& b = q.result.strain.bands[static_cast<size_t>(r.preferred)];
            if (b.found) {
              mean(k) = b.mean_db;
              spill(k) = b.spillover_db;
            }
          }
        }
        py::dict out;
        out["gain"] = gain;
        out["zeta"] = zeta;
        out["fc_hz"] = fc;
        out["gain_limit"] = limit;
        out["margin"] = margin;
        out["stable"] = stable;
        out["depth_db"] = depth;
        out["mean_db"] = mean;
        out["spillover_db"] = spill;
        out["seconds"] = r.seconds;
        return out;
      },
      py::arg("project"), py::arg("gains"), py::arg("zetas"), py::arg("fcs_hz"));

  m.def(
      "_cells",
      [](const io::Project& p, double fc_hz, const std::string& metric) {
        std::string out;
        const analysis::Metric rank_by = analysis::MetricFromString(metric);
        {
          py::gil_scoped_release release;
          const study::ModelSize size = ProjectSize(p);
          CheckResources(study::EstimateDesign(p, size, 1.0 + size.cells,
                                               "cells (" + std::to_string(size.cells) + ")"));
          const study::DesignSetup setup(p);
          out = study::CellsJson(setup, study::AnalyzeCells(setup, fc_hz), rank_by).dump();
        }
        return out;
      },
      py::arg("project"), py::arg("fc_hz"), py::arg("metric"));

  m.def(
      "_simulate",
      [](const io::Project& p, std::optional<double> duration_s, std::optional<double> amplitude,
         std::optional<std::string> excitation, bool time_series) {
        study::SimulateOptions options;
        options.duration_s = duration_s;
        options.amplitude_v = amplitude;
        if (excitation) std::tie(options.kind, options.input) = digital::ParseKindName(*excitation);
        options.record_commands = time_series;
        options.Validate();
        std::string summary;
        sysid::ExperimentResult r;
        sysid::ExperimentSpec spec;
        {
          py::gil_scoped_release release;
          {
            const double duration = options.duration_s.value_or(p.experiment.excitation.duration_s);
            io::Project experiment = study::ExperimentProject(p);
            if (options.input) experiment.experiment.excitation.input = *options.input;
            CheckResources(study::EstimateSimulation(
                experiment, ProjectSize(experiment), duration, time_series, false,
                "duration_s (" + std::to_string(duration) + " s)"));
          }
          const study::SimulationSetup setup = study::PrepareSimulation(p, options);
          spec = setup.spec;
          r = study::RunSimulation(setup);
          summary = study::ExperimentJson(r, spec).dump();
        }
        py::dict out;
        out["summary"] = summary;
        if (r.stable()) {
          out["f_hz"] = r.f_hz;
          out["estimated"] = r.estimated;
          out["digital"] = r.digital;
          out["continuous"] = r.continuous;
          out["coherence"] = r.coherence;
          if (r.tip) {
            out["tip_estimated"] = r.tip->estimated;
            out["tip_digital"] = r.tip->digital;
            out["tip_continuous"] = r.tip->continuous;
          }
          if (time_series) {
            const auto K = static_cast<py::ssize_t>(r.record.injected.size());
            const auto n = static_cast<py::ssize_t>(r.record.sensors.size());
            py::array_t<double> y({K, n}), u({K, n});
            auto yr = y.mutable_unchecked<2>();
            auto ur = u.mutable_unchecked<2>();
            for (py::ssize_t k = 0; k < K; ++k)
              for (py::ssize_t i = 0; i < n; ++i) {
                yr(k, i) = r.record.sensors[static_cast<size_t>(i)][static_cast<size_t>(k)];
                ur(k, i) = r.record.commands.empty()
                               ? 0.0
                               : r.record.commands[static_cast<size_t>(i)][static_cast<size_t>(k)];
              }
            out["fs_hz"] = r.record.fs_hz;
            out["injected"] = r.record.injected;
            out["sensors"] = y;
            out["commands"] = u;
          }
        }
        return out;
      },
      py::arg("project"), py::arg("duration_s"), py::arg("amplitude"), py::arg("excitation"),
      py::arg("time_series"));

  m.def(
      "_transmissibility",
      [](const control::LoopPlant& plant, const py::object& bank, const py::object& f_hz,
         const py::object& cell_in, const std::string& method, bool check_stability) {
        const lti::FrequencyGrid grid = PlantGrid(plant, f_hz);
        const control::ControllerBank b = BankFor(plant, bank);
        const int cell = CellIndex(cell_in, "cell", plant.num_cells());
        CheckLoopResources(plant, grid);
        const analysis::ClosedLoopMethod m = analysis::ClosedLoopMethodFromString(
            method == "auto" ? std::string(analysis::ToString(analysis::ClosedLoopMethod{}))
                             : method);
        Eigen::MatrixXcd open, closed;
        {
          py::gil_scoped_release release;
          if (check_stability) {
            // What `metabeam transmissibility` runs: the verdict first, no curve if unstable.
            study::TransmissibilityResult r =
                study::ComputeTransmissibility(plant, b, grid, cell - 1, m);
            if (r.status != study::TransmissibilityStatus::kComputed) {
              throw std::runtime_error(
                  "the closed loop is unstable (" + r.loop.stability.message +
                  "): it has no steady-state response; pass check_stability=False for the "
                  "formal ratio.");
            }
            open = std::move(r.open_loop.ratio);
            closed = std::move(r.closed_loop.ratio);
          } else {
            const lti::FrequencyResponse G = plant.LoopResponse(grid);
            open = analysis::OpenLoopTransmissibility(G, cell - 1).ratio;
            closed = analysis::ClosedLoopTransmissibility(G, b, cell - 1, m).ratio;
          }
        }
        return py::make_tuple(Eigen::VectorXd(grid.hz()), std::move(open), std::move(closed));
      },
      py::arg("plant"), py::arg("bank"), py::arg("f_hz"), py::arg("cell"), py::arg("method"),
      py::arg("check_stability"));

  m.def(
      "_stability",
      [](const control::LoopPlant& plant, const py::object& bank) {
        const control::ControllerBank b = BankFor(plant, bank);
        study::LoopStability r;
        std::string json;
        {
          py::gil_scoped_release release;
          r = study::AnalyzeLoop(plant, b);
          json = study::StabilityJson(r).dump();
        }
        py::dict out;
        out["stable"] = r.stability.stable;
        out["poles"] = Eigen::VectorXcd(r.stability.poles);
        out["message"] = r.stability.message;
        py::dict gl;
        gl["scale"] = r.limit.scale_limit;
        Eigen::VectorXd g(b.size());
        for (int i = 0; i < b.size(); ++i) g(i) = b[i].gain;
        gl["gains"] = Eigen::VectorXd(r.limit.scale_limit * g);
        gl["status"] = std::string(control::ToString(r.limit.status));
        out["gain_limit"] = gl;
        out["json"] = json;
        return out;
      },
      py::arg("plant"), py::arg("bank"));

  py::class_<ClosedLoop>(
      m, "ClosedLoop",
      "A plant's loop response on one grid, kept with its eigen-structure, for many "
      "closed-loop evaluations: ClosedLoop(plant, f_hz, cell=1).evaluate(bank) -> "
      "Transmissibility. No stability check (use metabeam.stability).")
      .def(py::init([](const control::LoopPlant& plant, const py::object& f_hz,
                       const py::object& cell_in) {
             const lti::FrequencyGrid grid = PlantGrid(plant, f_hz);
             const int cell = CellIndex(cell_in, "cell", plant.num_cells());
             CheckLoopResources(plant, grid);
             py::gil_scoped_release release;
             const lti::FrequencyResponse G = plant.LoopResponse(grid);
             return std::make_unique<ClosedLoop>(
                 plant, analysis::ClosedLoopEngine(G, cell - 1),
                 analysis::OpenLoopTransmissibility(G, cell - 1).ratio);
           }),
           py::arg("plant"), py::arg("f_hz") = py::none(), py::kw_only(), py::arg("cell") = 1,
           "The plant's response on a grid, evaluated once and kept with its eigen-structure "
           "for many closed-loop evaluations (the engine of sweeps and designs).")
      .def_property_readonly(
          "f_hz", [](const ClosedLoop& c) { return Eigen::VectorXd(c.engine.grid().hz()); })
      .def_property_readonly("cell", [](const ClosedLoop& c) { return c.engine.excitation() + 1; })
      .def_property_readonly("num_cells", [](const ClosedLoop& c) { return c.engine.num_cells(); })
      .def_readonly("open", &ClosedLoop::open, "Open-loop x_k/x_cell, complex (F, n).")
      .def(
          "curve",
          [](const ClosedLoop& c, const py::object& bank, const py::object& k) {
            const control::ControllerBank b = BankFor(c.plant, bank);
            const int n = c.engine.num_cells();
            const int sensor = k.is_none() ? n : CellIndex(k, "k", n);
            Eigen::VectorXcd ratio;
            {
              py::gil_scoped_release release;
              c.engine.EvaluateRatio(b, sensor - 1, &ratio);
            }
            return ratio;
          },
          py::arg("bank"), py::arg("k") = py::none(),
          "x_k/x_cell alone with `bank`'s controllers, a complex array (F,); k 1-based "
          "(default: the last cell). For identical controllers about 3× faster than "
          "evaluate(), which computes every sensor. Raises ValueError for a bank that does not "
          "fit the plant or a k that is not a cell.")
      .def(
          "_evaluate",
          [](const ClosedLoop& c, const py::object& bank) {
            const control::ControllerBank b = BankFor(c.plant, bank);
            analysis::Transmissibility t;
            {
              py::gil_scoped_release release;
              c.engine.Evaluate(b, &t);
            }
            return std::move(t.ratio);
          },
          py::arg("bank"));

  m.def(
      "_identify",
      [](const py::object& path, const py::object& f_hz, const py::object& H,
         std::vector<std::string> outputs, std::vector<std::string> inputs, const py::object& order,
         const py::object& max_order, const std::string& weight, bool symmetric, bool fit_d,
         bool reduce) {
        sysid::VectorFitOptions o;
        o.order = IntFrom(order, "order", 0, 1 << 20);
        o.max_order = IntFrom(max_order, "max_order", 1, 1 << 20);
        o.weight = sysid::FitWeightFromString(weight);
        if (o.weight == sysid::FitWeight::kUser) {
          throw std::invalid_argument(
              "weight must be \"uniform\" or \"inverse_magnitude\"; got \"" + weight + "\".");
        }
        o.symmetric = symmetric;
        o.fit_d = fit_d;
        if (reduce) o.realization_growth = sysid::VectorFitOptions::kReducedRealizationGrowth;
        study::Measurement meas;
        if (!path.is_none()) {
          meas = study::ReadMeasurement(PathFrom(path), outputs, inputs);
        } else {
          meas.matrix = FrfFrom(f_hz, H, std::move(outputs), std::move(inputs));
        }
        const lti::FrequencyResponse& r = meas.matrix.response;
        o.Validate(r.num_frequencies(), r.num_outputs(), r.num_inputs());
        CheckResources(study::EstimateIdentify(r.num_frequencies(), r.num_outputs(), r.num_inputs(),
                                               o.order > 0 ? o.order : o.max_order,
                                               o.order > 0
                                                   ? "order " + std::to_string(o.order)
                                                   : "max_order " + std::to_string(o.max_order)));
        std::optional<study::Identification> fitted;
        {
          py::gil_scoped_release release;
          fitted = study::IdentifyPlant(meas.matrix, o);
        }
        const study::Identification& id = *fitted;
        py::dict out;
        out["plant"] = control::LoopPlant(id.plant);
        out["report"] = study::IdentifyJson(id.fit.report).dump();
        py::list poles;
        for (const auto& [f, zeta] : id.poles_in_band) poles.append(py::make_tuple(f, zeta));
        out["poles_in_band"] = poles;
        out["seconds"] = id.seconds;
        out["quasi_static"] = id.quasi_static ? py::cast(id.quasi_static->message) : py::none();
        out["notes"] = meas.notes;
        return out;
      },
      py::arg("path"), py::arg("f_hz"), py::arg("H"), py::arg("outputs"), py::arg("inputs"),
      py::arg("order"), py::arg("max_order"), py::arg("weight"), py::arg("symmetric"),
      py::arg("fit_d"), py::arg("reduce"));
}
