// The Python module's projects, the beam model's twin and the FRF files (docs/python.md).

#include "convert.h"

namespace metabeam::python {

void BindProjects(py::module_& m) {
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
}

}  // namespace metabeam::python
