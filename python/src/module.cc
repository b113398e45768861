// The compiled part of the Python package `metabeam` (docs/python.md): the library's plants,
// controllers and closed loops with numpy arrays in and out. Every long computation releases
// the GIL; bad input raises ValueError with the library's message, a failed computation
// metabeam.ComputationError.

#include "convert.h"

namespace py = pybind11;
using namespace metabeam;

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

  python::BindPlants(m);
  python::BindProjects(m);
  python::BindStudies(m);
}
