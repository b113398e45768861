// The compiled part of the Python package `metabeam` (docs/python.md): the library's plants,
// controllers and closed loops with numpy arrays in and out. Every long computation releases
// the GIL; bad input raises ValueError with the library's message, a failed computation
// metabeam.ComputationError.

#include <pybind11/complex.h>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <complex>
#include <stdexcept>
#include <string>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/control/resonant_bank.h"
#include "metabeam/control/stability.h"
#include "metabeam/io/plant_json.h"
#include "metabeam/lti/frequency_grid.h"
#include "metabeam/lti/plant.h"

namespace py = pybind11;
using namespace metabeam;

namespace {

using ComplexArray = py::array_t<std::complex<double>>;

// A 1-D float64 array of frequencies in Hz, checked: finite and > 0.
lti::FrequencyGrid GridFrom(const py::array_t<double, py::array::c_style | py::array::forcecast>& f,
                            const char* name) {
  if (f.ndim() != 1)
    throw std::invalid_argument(std::string(name) + " must be a 1-D array of frequencies in Hz.");
  Eigen::VectorXd hz(f.shape(0));
  for (py::ssize_t k = 0; k < f.shape(0); ++k) hz(k) = f.at(k);
  return lti::FrequencyGrid::FromHz(hz);
}

// F×p×m complex array of a frequency response (copied into numpy's row-major layout).
ComplexArray ToArray(const lti::FrequencyResponse& G) {
  ComplexArray out({G.num_frequencies(), G.num_outputs(), G.num_inputs()});
  auto r = out.mutable_unchecked<3>();
  for (int k = 0; k < G.num_frequencies(); ++k)
    for (int i = 0; i < G.num_outputs(); ++i)
      for (int j = 0; j < G.num_inputs(); ++j) r(k, i, j) = G(k, i, j);
  return out;
}

}  // namespace

PYBIND11_MODULE(_metabeam, m) {
  m.doc() = "metabeam's C++ core (use the package `metabeam`).";
  static py::exception<std::runtime_error> computation(m, "ComputationError", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const std::invalid_argument& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const std::runtime_error& e) {
      computation(e.what());
    }
  });

  py::class_<lti::Plant>(m, "Plant")
      .def_static("load", &io::ReadPlantJson, py::arg("path"),
                  "Reads a plant file (JSON, as `metabeam run` writes plant.json).")
      .def(
          "save", [](const lti::Plant& p, const std::string& path) { io::WritePlantJson(p, path); },
          py::arg("path"))
      .def_property_readonly("num_cells", &lti::Plant::num_cells)
      .def_property_readonly("qs_gain", &lti::Plant::QuasiStaticGains,
                             "Quasi-static collocated gains G_ii^qs (V/V), one per cell.")
      .def(
          "frequency_response",
          [](const lti::Plant& p,
             const py::array_t<double, py::array::c_style | py::array::forcecast>& f_hz) {
            const lti::FrequencyGrid grid = GridFrom(f_hz, "f_hz");
            lti::FrequencyResponse G;
            {
              py::gil_scoped_release release;
              G = p.LoopResponse(grid);
            }
            return ToArray(G);
          },
          py::arg("f_hz"), "G(jω) of the loop block as a complex array (F, n, n).");
}
