#pragma once
// The Python module's conversions between Python values and the library's, and the checks they
// make (python/src/*.cc): numpy arrays, frequency grids, indices, paths, a dict as a project's
// TOML, the memory budget of a call, the bank a Python object stands for. Every function
// throws std::invalid_argument naming the argument and the value it refuses.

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

namespace metabeam::python {

namespace py = pybind11;

using ComplexArray = py::array_t<std::complex<double>>;

using RealArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using ComplexInput = py::array_t<std::complex<double>, py::array::c_style | py::array::forcecast>;

/// repr() of a Python value, for messages.
std::string Repr(const py::handle& v);
/// A float64 array of `v`; refuses complex values (their imaginary part), strings, objects.
RealArray RealFrom(const py::object& v, const std::string& name);
/// A complex128 array of `v`; refuses strings and objects.
ComplexInput ComplexFrom(const py::object& v, const std::string& name);
/// A 1-D array of frequencies in Hz: at least one, each finite and >= 0 Hz.
lti::FrequencyGrid GridFrom(const py::object& v, const char* name);
/// A real 2-D matrix of `v`.
Eigen::MatrixXd MatrixFrom(const py::object& v, const std::string& name);
/// An integer of `v` in [lo, hi] (bools and non-integral numbers refused).
int IntFrom(const py::handle& v, const std::string& name, long long lo, long long hi);
/// A 1-based cell index in 1…n.
int CellIndex(const py::handle& v, const std::string& name, int n);
/// A list of 0-based channel indices (range-checked against the state space later).
std::vector<int> IndexList(const py::object& v, const std::string& name);
/// A file system path of a str or os.PathLike.
std::string PathFrom(const py::object& v, const char* name = "path");
/// F×p×m complex array of a frequency response without a copy (the response moved into the
/// array's owner, each frequency's block viewed column-major).
ComplexArray ToArray(lti::FrequencyResponse G);
/// The state space of a model plant; ValueError naming the data for a measured one.
const lti::StateSpace& StateSpace(const control::LoopPlant& p);
/// The grid asked for, or (None) a measured plant's own.
lti::FrequencyGrid PlantGrid(const control::LoopPlant& p, const py::object& f_hz);
/// An FRF matrix of f_hz (F,) and H (F, p, m), with channel names (default out1…, in1…).
io::FrfMatrix FrfFrom(const py::object& f_hz, const py::object& H_in,
                      std::vector<std::string> outputs, std::vector<std::string> inputs);
/// A dict shaped as the project file as a TOML table; `prefix` names its place in errors,
/// `depth` its nesting (bounded: a value that contains itself ends with an error).
toml::table TomlTable(const py::dict& d, const std::string& prefix, int depth);
/// A scalar or one value per cell into a bank spec's scalar and list fields (None: unchanged).
void ScalarOrList(const py::object& v, const char* name, double* scalar, std::vector<double>* list);
/// The memory budget of a call (METABEAM_MAX_MEMORY or half the physical memory).
study::ResourceBudget Budget();
/// study::CheckBudget of `estimate` against Budget().
void CheckResources(const study::ResourceEstimate& estimate);
/// The sizes of a project's plant, its beam model checked against Budget() first.
study::ModelSize ProjectSize(const io::Project& project);
/// The budget of a loop on `grid`: G and the outputs, evaluated piecewise, or with `kept` the
/// response kept whole with the engine's caches (ClosedLoop).
void CheckLoopResources(const control::LoopPlant& plant, const lti::FrequencyGrid& grid,
                        bool kept = false);
/// A bank given by its own values alone (gains and signs explicit; n the lists' length, or 1).
control::ControllerBank ExplicitBank(const control::ResonantBankSpec& s);
/// The bank for `plant`: a ControllerBank as it is, or a ResonantBank resolved for the plant.
control::ControllerBank BankFor(const control::LoopPlant& plant, const py::object& bank);

// A plant's response on one grid with the engine's cached eigen-structure (ClosedLoop in
// Python).
struct ClosedLoop {
  ClosedLoop(control::LoopPlant p, analysis::ClosedLoopEngine e, Eigen::MatrixXcd o)
      : plant(std::move(p)), engine(std::move(e)), open(std::move(o)) {}
  control::LoopPlant plant;
  analysis::ClosedLoopEngine engine;
  Eigen::MatrixXcd open;
};

// The module's parts, one per file.
void BindPlants(py::module_& m);    // bind_plant.cc: Plant, banks, closed loops, stability
void BindProjects(py::module_& m);  // bind_project.cc: Project, Twin, FRF files
void BindStudies(py::module_& m);   // bind_study.cc: design, sweep, cells, simulate, identify

}  // namespace metabeam::python
