// The Python module's studies: design, sweep, cells, the experiment and identification
// (docs/python.md).

#include "convert.h"

namespace metabeam::python {

void BindStudies(py::module_& m) {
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

}  // namespace metabeam::python
