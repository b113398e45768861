// The Python module's plants, controller banks, closed loops and stability (docs/python.md).

#include "convert.h"

namespace metabeam::python {

void BindPlants(py::module_& m) {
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
                             "Whether every cell has the same controller (the eigen route).")
      .def_property_readonly("common_law", &control::ControllerBank::HasCommonLaw,
                             "Whether every cell has the same ζ and f_c, whatever its gain and "
                             "sign (the eigen route of the gains' direction, when gains > 0).")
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
             CheckLoopResources(plant, grid, true);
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
          "(default: the last cell). On the eigen routes (identical controllers, or gains "
          "with one ζ and f_c) about 3× faster than evaluate(), which computes every sensor. "
          "Raises ValueError for a bank that does not "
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
}

}  // namespace metabeam::python
