#pragma once
/// @file
/// The plant a project describes, as every command and front end loads it: built from the
/// project's beam model (with the twin's mode shapes and notes), read from its plant file, or
/// read from a measured FRF matrix (analysed on its grid, or vector fitted first).

#include <optional>
#include <string>
#include <vector>

#include "metabeam/beam/beam_spec.h"
#include "metabeam/beam/twin.h"
#include "metabeam/control/controller_bank.h"
#include "metabeam/control/loop_plant.h"
#include "metabeam/io/project.h"
#include "metabeam/lti/plant.h"
#include "metabeam/sysid/vector_fit.h"

namespace metabeam::study {

/// A project's plant and where it came from.
struct ProjectPlant {
  /// The plant: a state-space model (twin, plant file, fitted FRF), or a measured response.
  control::LoopPlant plant;
  std::optional<beam::Twin> twin;  ///< set for a beam model (modes, slope differences, notes)
  /// One line for reports and summaries: "beam model: 7 cells, 21 modes (10.22–1.2e+04 Hz),
  /// 350 DOFs", the plant file's path, or the measured file with its size.
  std::string description;
  /// What loading decided that a user should know (a measured plant's G^qs, the readers'
  /// assumptions, the fit's order), one line each.
  std::vector<std::string> notes;
};

/// Builds the twin of `spec` (the project's beam model, or a variant of it) with errors about
/// the model (e.g. more modes than the mesh has DOFs) prefixed with the project file.
/// @throws std::invalid_argument naming the project file and the key.
/// The project's controllers ([controller]) for `plant`: control::MakeResonantBank with its
/// errors placed at the key they are about ("seed.toml:88: controller.gains must have one entry
/// per cell (7); got 2."). @throws std::invalid_argument as MakeResonantBank does.
control::ControllerBank MakeProjectBank(const io::Project& project,
                                        const control::LoopPlant& plant);

beam::Twin BuildProjectTwin(const io::Project& project, const beam::BeamSpec& spec);

/// The description line of a twin (see ProjectPlant::description).
std::string DescribeTwin(const beam::Twin& twin);

/// Loads the project's plant: the beam model's twin, the plant file, or the measured FRF
/// ([plant] frf): its channels selected by plant.sensors and plant.actuators, G^qs read on
/// its low-frequency plateau (sysid::EstimateMeasuredQuasiStaticGain), and with model = "fit"
/// a vector-fitted model (IdentifyPlant, automatic order).
/// @throws std::invalid_argument as BuildProjectTwin or the files' readers, or for a measured
///         file whose channels do not form a square loop, naming the file and the channels.
ProjectPlant LoadProjectPlant(const io::Project& project);

/// The project as the sampled-data experiment needs it: a beam model keeps its modes up to
/// modes.cutoff_factor × f_s (sysid::ExperimentBeamSpec); a plant file is used as it is.
io::Project ExperimentProject(io::Project project);

/// How plant.model = "fit" fits a measured loop: the automatic order, weights 1/|G_ij| (each
/// entry fitted to its own relative accuracy, so the small cross-couplings that set x_n/x_1 in
/// a bandgap count as much as the collocated entries) and symmetric residues (collocated piezo
/// pairs are reciprocal, G_ij = G_ji; assumption, see docs/measured-data.md).
sysid::VectorFitOptions MeasuredPlantFitOptions();

/// The analysis grid of a project on `plant`: a measured plant's own grid (a project that also
/// sets [analysis] f_start_hz, f_stop_hz, points or spacing gets a note in `notes`, if given),
/// else the [analysis] grid.
lti::FrequencyGrid ProjectGrid(const io::Project& project, const control::LoopPlant& plant,
                               std::vector<std::string>* notes = nullptr);

/// Why a measured plant without a model skips what needs a state space, in one line:
/// "<what> skipped: the plant is a measured FRF without a model (plant.model = \"none\");
/// set plant.model = \"fit\" to run it on a fitted model".
std::string NeedsModelNote(const std::string& what);

/// The beam model with an ideal sensor: the charge amplifier's feedback resistance R_f and the
/// voltage-mode input resistance R multiplied by 1e6, which moves the sensor's high-pass
/// corner six decades down (below any grid) and leaves everything else as it was. Used to
/// tell how much of the gap between the true and the quasi-static gain limit the high-pass
/// causes (docs/design/0002-bandgap-design.md).
beam::BeamSpec WithoutSensorHighPass(beam::BeamSpec spec);

}  // namespace metabeam::study
