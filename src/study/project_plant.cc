#include "metabeam/study/project_plant.h"

#include <fmt/format.h>

#include <stdexcept>
#include <utility>

#include "metabeam/io/plant_json.h"
#include "metabeam/study/identify.h"
#include "metabeam/study/loop.h"
#include "metabeam/sysid/experiment.h"
#include "metabeam/sysid/quasi_static.h"

namespace metabeam::study {

control::ControllerBank MakeProjectBank(const io::Project& project,
                                        const control::LoopPlant& plant) {
  try {
    return control::MakeResonantBank(plant, project.controller.bank);
  } catch (const std::invalid_argument& e) {
    // The message names its key ("controller.gains ...", or a gain fraction's G_ii^qs): place
    // it at that key's line.
    const std::string what = e.what();
    std::string key = "controller.gain_fraction";
    if (const size_t at = what.find("controller."); at != std::string::npos) {
      const size_t end = what.find_first_not_of("abcdefghijklmnopqrstuvwxyz_.", at);
      key = what.substr(at, end == std::string::npos ? std::string::npos : end - at);
      while (!key.empty() && key.back() == '.') key.pop_back();
    }
    if (!project.key_lines.count(key) && project.key_lines.count("controller")) key = "controller";
    throw std::invalid_argument(fmt::format("{}: {}", io::KeyPlace(project, key), what));
  }
}

beam::Twin BuildProjectTwin(const io::Project& project, const beam::BeamSpec& spec) {
  try {
    return beam::BuildTwin(spec);
  } catch (const beam::SpecError& e) {
    throw std::invalid_argument(fmt::format("{}: {}", project.path, e.what()));
  }
}

std::string DescribeTwin(const beam::Twin& twin) {
  const auto& f = twin.frequencies_hz;
  return fmt::format("beam model: {} cells, {} modes ({:.4g}–{:.4g} Hz), {} DOFs",
                     twin.spec.num_cells(), twin.mechanical.num_modes(), f(0), f(f.size() - 1),
                     twin.num_dofs);
}

sysid::VectorFitOptions MeasuredPlantFitOptions() {
  sysid::VectorFitOptions o;
  o.weight = sysid::FitWeight::kInverseMagnitude;
  o.symmetric = true;
  return o;
}

namespace {

ProjectPlant LoadMeasuredPlant(const io::Project& project, const io::MeasuredPlantConfig& config) {
  const std::string place = io::KeyPlace(project, "plant.frf");
  auto described = [&](const lti::FrequencyResponse& r) {
    const Eigen::VectorXd hz = r.grid().hz();
    return fmt::format("measured FRF {}: {} cells, {} points ({:.4g}–{:.4g} Hz)", config.frf,
                       r.num_outputs(), r.num_frequencies(), hz(0), hz(hz.size() - 1));
  };
  try {
    if (config.model == "none") {
      control::NyquistOptions options;
      options.open_loop_unstable_poles = config.unstable_poles;
      MeasuredLoop loop = ReadMeasuredLoop(config.frf, config.sensors, config.actuators, options);
      std::string description = described(*loop.plant.measured());
      return {std::move(loop.plant), std::nullopt, std::move(description), std::move(loop.notes)};
    }
    Measurement m = ReadMeasurement(config.frf, config.sensors, config.actuators);
    CheckSquareLoop(m.matrix, config.frf);
    std::vector<std::string> notes;
    for (const std::string& note : m.notes)
      notes.push_back(fmt::format("{}: {}", config.frf, note));
    std::string description = described(m.matrix.response);
    Identification id = IdentifyPlant(m.matrix, MeasuredPlantFitOptions());
    const sysid::VectorFitReport& r = id.fit.report;
    notes.push_back(
        fmt::format("{}: fitted by vector fitting: {} poles, worst RMS relative "
                    "error per entry {:.3g}",
                    config.frf, r.order, r.worst_rms_rel_error));
    if (id.quasi_static)
      notes.push_back(fmt::format("{}: {}", config.frf, id.quasi_static->message));
    description += fmt::format(", fitted ({} poles)", r.order);
    return {control::LoopPlant(std::move(id.plant)), std::nullopt, std::move(description),
            std::move(notes)};
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("{}: plant.frf: {}", place, e.what()));
  }
}

}  // namespace

ProjectPlant LoadProjectPlant(const io::Project& project) {
  if (project.beam) {
    beam::Twin twin = BuildProjectTwin(project, *project.beam);
    std::string description = DescribeTwin(twin);
    lti::Plant plant = twin.plant;
    return {control::LoopPlant(std::move(plant)), std::move(twin), std::move(description), {}};
  }
  if (project.measured_plant) return LoadMeasuredPlant(project, *project.measured_plant);
  return {control::LoopPlant(io::ReadPlantJson(project.plant_file)),
          std::nullopt,
          project.plant_file,
          {}};
}

lti::FrequencyGrid ProjectGrid(const io::Project& project, const control::LoopPlant& plant,
                               std::vector<std::string>* notes) {
  if (!plant.measured()) return io::AnalysisGrid(project.analysis);
  const lti::FrequencyGrid& grid = plant.measured()->grid();
  if (notes) {
    std::string given;
    for (const char* key :
         {"analysis.f_start_hz", "analysis.f_stop_hz", "analysis.points", "analysis.spacing"}) {
      if (project.key_lines.count(key))
        given += fmt::format("{}{}", given.empty() ? "" : ", ", key);
    }
    if (!given.empty()) {
      const Eigen::VectorXd hz = grid.hz();
      notes->push_back(fmt::format(
          "{}: {} not used: a measured plant is analysed on its measured grid ({} points, "
          "{:.4g}–{:.4g} Hz), not resampled",
          project.path, given, grid.size(), hz(0), hz(hz.size() - 1)));
    }
  }
  return grid;
}

std::string NeedsModelNote(const std::string& what) {
  return fmt::format(
      "{} skipped: the plant is a measured FRF without a model (plant.model = \"none\"); set "
      "plant.model = \"fit\" to run it on a fitted model",
      what);
}

io::Project ExperimentProject(io::Project project) {
  if (project.beam)
    project.beam = sysid::ExperimentBeamSpec(*project.beam, project.experiment.digital.fs_hz);
  return project;
}

beam::BeamSpec WithoutSensorHighPass(beam::BeamSpec spec) {
  // Six decades: the seed's 0.4 Hz corner moves to 0.4 µHz, far below any analysis grid.
  constexpr double kResistanceFactor = 1e6;
  spec.electrical.charge_amplifier.feedback_resistance *= kResistanceFactor;
  spec.electrical.voltage_mode.input_resistance *= kResistanceFactor;
  return spec;
}

}  // namespace metabeam::study
