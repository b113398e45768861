#pragma once
/// @file
/// The plant a project describes, as every command and front end loads it: built from the
/// project's beam model (with the twin's mode shapes and notes) or read from its plant file.

#include <optional>
#include <string>

#include "metabeam/beam/beam_spec.h"
#include "metabeam/beam/twin.h"
#include "metabeam/control/controller_bank.h"
#include "metabeam/io/project.h"
#include "metabeam/lti/plant.h"

namespace metabeam::study {

/// A project's plant and where it came from.
struct ProjectPlant {
  lti::Plant plant;
  std::optional<beam::Twin> twin;  ///< set for a beam model (modes, slope differences, notes)
  /// One line for reports and summaries: "beam model: 7 cells, 21 modes (10.22–1.2e+04 Hz),
  /// 350 DOFs", or the plant file's path.
  std::string description;
};

/// Builds the twin of `spec` (the project's beam model, or a variant of it) with errors about
/// the model (e.g. more modes than the mesh has DOFs) prefixed with the project file.
/// @throws std::invalid_argument naming the project file and the key.
/// The project's controllers ([controller]) for `plant`: control::MakeResonantBank with its
/// errors placed at the key they are about ("seed.toml:88: controller.gains must have one entry
/// per cell (7); got 2."). @throws std::invalid_argument as MakeResonantBank does.
control::ControllerBank MakeProjectBank(const io::Project& project, const lti::Plant& plant);

beam::Twin BuildProjectTwin(const io::Project& project, const beam::BeamSpec& spec);

/// The description line of a twin (see ProjectPlant::description).
std::string DescribeTwin(const beam::Twin& twin);

/// Loads the project's plant: the beam model's twin, or the plant file.
/// @throws std::invalid_argument as BuildProjectTwin or the plant file's reader.
ProjectPlant LoadProjectPlant(const io::Project& project);

/// The project as the sampled-data experiment needs it: a beam model keeps its modes up to
/// modes.cutoff_factor × f_s (sysid::ExperimentBeamSpec); a plant file is used as it is.
io::Project ExperimentProject(io::Project project);

/// The beam model with an ideal sensor: the charge amplifier's feedback resistance R_f and the
/// voltage-mode input resistance R multiplied by 1e6, which moves the sensor's high-pass
/// corner six decades down (below any grid) and leaves everything else as it was. Used to
/// tell how much of the gap between the true and the quasi-static gain limit the high-pass
/// causes (docs/design/0002-bandgap-design.md).
beam::BeamSpec WithoutSensorHighPass(beam::BeamSpec spec);

}  // namespace metabeam::study
