#include "metabeam/study/project_plant.h"

#include <fmt/format.h>

#include <stdexcept>
#include <utility>

#include "metabeam/io/plant_json.h"
#include "metabeam/sysid/experiment.h"

namespace metabeam::study {

control::ControllerBank MakeProjectBank(const io::Project& project, const lti::Plant& plant) {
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

ProjectPlant LoadProjectPlant(const io::Project& project) {
  if (project.beam) {
    beam::Twin twin = BuildProjectTwin(project, *project.beam);
    std::string description = DescribeTwin(twin);
    lti::Plant plant = twin.plant;
    return {std::move(plant), std::move(twin), std::move(description)};
  }
  return {io::ReadPlantJson(project.plant_file), std::nullopt, project.plant_file};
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
