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
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/beam/twin.h"
#include "metabeam/control/resonant_bank.h"
#include "metabeam/control/stability.h"
#include "metabeam/io/frf_file.h"
#include "metabeam/io/plant_json.h"
#include "metabeam/io/project.h"
#include "metabeam/lti/eigenvalues.h"
#include "metabeam/lti/frequency_grid.h"
#include "metabeam/lti/plant.h"
#include "metabeam/report/report.h"
#include "metabeam/study/design.h"
#include "metabeam/study/project_plant.h"
#include "metabeam/study/run.h"
#include "metabeam/study/simulate.h"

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

// A scalar or one value per cell into the spec's scalar and list fields.
void ScalarOrList(const py::object& v, const char* name, double* scalar,
                  std::vector<double>* list) {
  if (v.is_none()) return;
  if (py::isinstance<py::float_>(v) || py::isinstance<py::int_>(v)) {
    *scalar = v.cast<double>();
    return;
  }
  try {
    *list = v.cast<std::vector<double>>();
  } catch (const py::cast_error&) {
    throw std::invalid_argument(std::string(name) +
                                " must be a number or a sequence of numbers, one per cell.");
  }
}

// The bank for `plant`: a ControllerBank as it is, or a ResonantBank resolved for the plant.
control::ControllerBank BankFor(const lti::Plant& plant, const py::object& bank) {
  if (py::isinstance<control::ControllerBank>(bank)) return bank.cast<control::ControllerBank>();
  if (py::isinstance<control::ResonantBankSpec>(bank))
    return control::MakeResonantBank(plant, bank.cast<control::ResonantBankSpec>());
  throw std::invalid_argument("bank must be a metabeam.ResonantBank or a ControllerBank.");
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
      .def(py::init([](Eigen::MatrixXd A, Eigen::MatrixXd B, Eigen::MatrixXd C, Eigen::MatrixXd D,
                       std::vector<int> actuators, std::vector<int> sensors,
                       std::vector<std::string> inputs, std::vector<std::string> outputs,
                       std::vector<int> disturbances, std::vector<int> performance) {
             lti::StateSpace ss(std::move(A), std::move(B), std::move(C), std::move(D),
                                std::move(inputs), std::move(outputs));
             return lti::Plant(std::move(ss),
                               lti::ChannelRoles{std::move(actuators), std::move(sensors),
                                                 std::move(disturbances), std::move(performance)});
           }),
           py::arg("A"), py::arg("B"), py::arg("C"), py::arg("D"), py::kw_only(),
           py::arg("actuators"), py::arg("sensors"), py::arg("inputs") = std::vector<std::string>{},
           py::arg("outputs") = std::vector<std::string>{},
           py::arg("disturbances") = std::vector<int>{},
           py::arg("performance") = std::vector<int>{},
           "A plant from its state space: cell i is actuator input actuators[i] (0-based) and "
           "sensor output sensors[i].")
      .def(
          "poles",
          [](const lti::Plant& p) {
            return lti::Eigenvalues(p.state_space().A(), "Plant.poles()");
          },
          "The open-loop poles (eigenvalues of A), rad/s.")
      .def_property_readonly("A", [](const lti::Plant& p) { return p.state_space().A(); })
      .def_property_readonly("B", [](const lti::Plant& p) { return p.state_space().B(); })
      .def_property_readonly("C", [](const lti::Plant& p) { return p.state_space().C(); })
      .def_property_readonly("D", [](const lti::Plant& p) { return p.state_space().D(); })
      .def_property_readonly("inputs",
                             [](const lti::Plant& p) { return p.state_space().input_names(); })
      .def_property_readonly("outputs",
                             [](const lti::Plant& p) { return p.state_space().output_names(); })
      .def_property_readonly("actuators", [](const lti::Plant& p) { return p.roles().actuators; })
      .def_property_readonly("sensors", [](const lti::Plant& p) { return p.roles().sensors; })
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

  py::class_<control::ControllerBank>(m, "ControllerBank")
      .def_property_readonly("num_cells", &control::ControllerBank::size)
      .def(
          "frequency_response",
          [](const control::ControllerBank& b,
             const py::array_t<double, py::array::c_style | py::array::forcecast>& f_hz) {
            return Eigen::MatrixXcd(b.Evaluate(GridFrom(f_hz, "f_hz")));
          },
          py::arg("f_hz"), "C_i(jω) per frequency and cell, a complex array (F, n).");

  py::class_<control::ResonantBankSpec>(m, "ResonantBank")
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
          "for_plant",
          [](const control::ResonantBankSpec& s, const lti::Plant& p) {
            return control::MakeResonantBank(p, s);
          },
          py::arg("plant"), "The bank resolved for a plant (gains and signs per cell).")
      .def_readonly("fc_hz", &control::ResonantBankSpec::fc_hz)
      .def_readonly("zeta", &control::ResonantBankSpec::zeta);

  py::class_<io::Project>(m, "Project")
      .def_static("load", &io::ReadProject, py::arg("path"),
                  "Reads a project file (TOML, docs/project-file.md).")
      .def_static(
          "from_text",
          [](const std::string& text, const std::string& name) {
            return io::ParseProject(text, name);
          },
          py::arg("text"), py::arg("name") = "project.toml",
          "Parses a project file's text; `name` places relative paths and messages.")
      .def_property_readonly("path", [](const io::Project& p) { return p.path; })
      .def(
          "plant",
          [](const io::Project& p) {
            py::gil_scoped_release release;
            return study::LoadProjectPlant(p).plant.model();
          },
          "The project's plant: the beam model's twin, the plant file or a fitted FRF.")
      .def(
          "_run",
          [](const io::Project& p, const std::string& out, bool experiment) {
            study::StudyOptions options;
            options.experiment = experiment;
            std::string summary;
            {
              py::gil_scoped_release release;
              if (!out.empty()) report::CheckReportDestination(out, {p.path}, {});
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

  py::class_<beam::Twin>(m, "Twin")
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
      .def_readonly("plant", &beam::Twin::plant)
      .def_readonly("notes", &beam::Twin::notes);

  m.def(
      "read_frf",
      [](const std::string& path) {
        std::vector<std::string> notes;
        const io::FrfMatrix f = io::ReadFrfFile(path, &notes);
        py::dict out;
        out["f_hz"] = Eigen::VectorXd(f.response.grid().hz());
        out["H"] = ToArray(f.response);
        py::list outputs, inputs;
        for (const auto& c : f.outputs) outputs.append(c.name);
        for (const auto& c : f.inputs) inputs.append(c.name);
        out["outputs"] = outputs;
        out["inputs"] = inputs;
        out["function"] = std::string(lti::ToString(f.function));
        if (f.coherence) out["coherence"] = ToArray(*f.coherence);
        out["notes"] = notes;
        return out;
      },
      py::arg("path"),
      "Reads an FRF file (UFF58 .uff/.unv, MATLAB .mat, .csv): a dict with f_hz, H (F, p, m), "
      "outputs, inputs, function, coherence (if any) and notes.");
  m.def(
      "write_frf",
      [](const std::string& path,
         const py::array_t<double, py::array::c_style | py::array::forcecast>& f_hz,
         const py::array_t<std::complex<double>, py::array::c_style | py::array::forcecast>& H,
         std::vector<std::string> outputs, std::vector<std::string> inputs) {
        const lti::FrequencyGrid grid = GridFrom(f_hz, "f_hz");
        if (H.ndim() != 3 || H.shape(0) != grid.size()) {
          throw std::invalid_argument("H must be a complex array (F, p, m) with F = len(f_hz) = " +
                                      std::to_string(grid.size()) + ".");
        }
        const int p = static_cast<int>(H.shape(1)), q = static_cast<int>(H.shape(2));
        io::FrfMatrix f;
        f.response = lti::FrequencyResponse(grid, p, q, inputs, outputs);
        auto r = H.unchecked<3>();
        for (int k = 0; k < grid.size(); ++k)
          for (int i = 0; i < p; ++i)
            for (int j = 0; j < q; ++j) f.response(k, i, j) = r(k, i, j);
        for (const auto& name : f.response.output_names()) f.outputs.push_back({name});
        for (const auto& name : f.response.input_names()) f.inputs.push_back({name});
        io::WriteFrfFile(f, path);
      },
      py::arg("path"), py::arg("f_hz"), py::arg("H"),
      py::arg("outputs") = std::vector<std::string>{},
      py::arg("inputs") = std::vector<std::string>{},
      "Writes an FRF file; the format follows the extension (.uff, .mat, .csv).");

  m.def(
      "_design",
      [](const io::Project& p, std::vector<double> targets_hz,
         std::optional<std::pair<double, double>> band_hz) {
        std::string out;
        {
          py::gil_scoped_release release;
          const study::DesignSetup setup(p);
          study::DesignOptions options;
          options.targets_hz = std::move(targets_hz);
          options.band_hz = band_hz;
          options.Validate();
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
          const study::DesignSetup setup(p);
          study::SweepOptions options;
          options.gains = std::move(gains);
          options.zetas = std::move(zetas);
          options.fcs_hz = std::move(fcs_hz);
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
      [](const lti::Plant& plant, const py::object& bank,
         const py::array_t<double, py::array::c_style | py::array::forcecast>& f_hz, int cell) {
        const lti::FrequencyGrid grid = GridFrom(f_hz, "f_hz");
        const control::ControllerBank b = BankFor(plant, bank);
        if (cell < 1 || cell > plant.num_cells()) {
          throw std::invalid_argument("cell must be in 1…" + std::to_string(plant.num_cells()) +
                                      "; got " + std::to_string(cell) + ".");
        }
        Eigen::MatrixXcd open, closed;
        {
          py::gil_scoped_release release;
          const lti::FrequencyResponse G = plant.LoopResponse(grid);
          open = analysis::OpenLoopTransmissibility(G, cell - 1).ratio;
          closed = analysis::ClosedLoopTransmissibility(G, b, cell - 1).ratio;
        }
        return py::make_tuple(open, closed);
      },
      py::arg("plant"), py::arg("bank"), py::arg("f_hz"), py::arg("cell"));

  m.def(
      "_stability",
      [](const lti::Plant& plant, const py::object& bank) {
        const control::ControllerBank b = BankFor(plant, bank);
        control::StabilityReport r;
        control::GainLimit limit;
        {
          py::gil_scoped_release release;
          r = control::AnalyzeStability(plant, b);
          limit = control::FindGainLimit(plant, b);
        }
        py::dict out;
        out["stable"] = r.stable;
        out["poles"] = Eigen::VectorXcd(r.poles);
        out["message"] = r.message;
        py::dict gl;
        gl["scale"] = limit.scale_limit;
        gl["gains"] = Eigen::VectorXd(limit.scale_limit * [&] {
          Eigen::VectorXd g(b.size());
          for (int i = 0; i < b.size(); ++i) g(i) = b[i].gain;
          return g;
        }());
        gl["status"] = std::string(control::ToString(limit.status));
        out["gain_limit"] = gl;
        return out;
      },
      py::arg("plant"), py::arg("bank"));
}
