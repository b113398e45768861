#pragma once
/// @file
/// The description of a piezo-laminated cantilever metabeam (docs/theory.md §2, §3, §10).
///
/// Units are SI throughout (m, Pa, kg/m³, F, Ω). The defaults are the seed configuration of
/// docs/theory.md §10; `BeamSpec::Seed()` returns it with the seed's seven cell positions.
/// Field names in validation messages are those of the project file (docs/project-file.md), so
/// that a message can be traced to the key that set the value.

#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace metabeam::beam {

/// A face of the beam: the top face is at z = +h/2, the bottom face at z = −h/2.
enum class Face { kTop, kBottom };

/// "top" or "bottom".
const char* ToString(Face face);
/// @throws std::invalid_argument naming the accepted values.
Face FaceFromString(const std::string& name);

/// The host beam: a uniform rectangular aluminium strip, clamped at x = 0.
struct HostBeam {
  double length = 0.400;         ///< L, m (docs/theory.md §10, A)
  double width = 0.020;          ///< b, m (docs/theory.md §10, A)
  double thickness = 0.002;      ///< h, m (docs/theory.md §10, A)
  double youngs_modulus = 69e9;  ///< E, Pa (seed paper: aluminium)
  double density = 2700.0;       ///< ρ, kg/m³ (seed paper: aluminium)

  /// Field-by-field equality.
  bool operator==(const HostBeam&) const = default;
};

/// The polymer laminate that carries the ceramic (PI DuraAct P-876.SP1).
struct Laminate {
  double length = 0.016;        ///< along the beam, m (docs/theory.md §10, A: datasheet recalled)
  double width = 0.013;         ///< across the beam, m (docs/theory.md §10, A)
  double thickness = 0.5e-3;    ///< m (docs/theory.md §10, A)
  double youngs_modulus = 3e9;  ///< Pa (docs/theory.md §10, A)
  double density = 1800.0;      ///< kg/m³ (docs/theory.md §10, A)

  /// Field-by-field equality.
  bool operator==(const Laminate&) const = default;
};

/// The piezoceramic plate inside the laminate (PIC255), centred in it along and across.
struct Ceramic {
  double length = 0.010;                ///< along the beam, m (docs/theory.md §10, A)
  double width = 0.010;                 ///< across the beam b_p, m (docs/theory.md §10, A)
  double thickness = 0.2e-3;            ///< m (docs/theory.md §10, A)
  double offset = 0.15e-3;              ///< laminate between the bonded face and the ceramic, m (A)
  double d31 = -180e-12;                ///< C/N (PIC255 datasheet, recalled)
  double s11e = 16.1e-12;               ///< compliance s11^E, m²/N (PIC255 datasheet, recalled)
  double relative_permittivity = 1750;  ///< ε33^T/ε0 (PIC255 datasheet, recalled)
  double density = 7800.0;              ///< kg/m³ (PIC255 datasheet, recalled)

  double youngs_modulus() const { return 1.0 / s11e; }  ///< 1/s11^E, Pa
  double e31() const { return d31 / s11e; }             ///< e31 = d31/s11^E, C/m²
  /// Free capacitance ε33^T ε0 · length · width / thickness, F.
  double capacitance() const;

  /// Field-by-field equality.
  bool operator==(const Ceramic&) const = default;
};

/// An optional bond layer between the beam surface and the laminate.
struct Bond {
  double thickness = 0.0;       ///< m; 0 means no bond layer (docs/theory.md §10)
  double youngs_modulus = 0.0;  ///< Pa
  double density = 0.0;         ///< kg/m³

  /// Field-by-field equality.
  bool operator==(const Bond&) const = default;
};

/// The patch of every cell: each cell carries one laminate on each face of the beam, one
/// driven as the actuator and the other read as the sensor ("back to back", seed paper §2).
struct PatchSpec {
  Laminate laminate;
  Ceramic ceramic;
  Bond bond;
  Face actuator_face = Face::kTop;
  Face sensor_face = Face::kBottom;

  /// Field-by-field equality.
  bool operator==(const PatchSpec&) const = default;
};

/// Modal damping: one ratio for every mode, with per-mode overrides.
struct DampingSpec {
  double zeta = 0.01;                            ///< docs/theory.md §10 (A)
  std::vector<std::pair<int, double>> per_mode;  ///< (1-based mode number, ζ) overrides

  /// Field-by-field equality.
  bool operator==(const DampingSpec&) const = default;
};

/// How the sensor patch is read.
enum class Sensing {
  kChargeAmplifier,  ///< paper eq. 1: V/Q = −R_f s / ((R_f C_f s + 1)(R_i (C_p + C_s) s + 1))
  kVoltage,          ///< the patch across an input resistance R: V/Q = R s / (R C_p s + 1)
};

/// "charge_amplifier" or "voltage", as the project file spells them.
const char* ToString(Sensing sensing);
/// @throws std::invalid_argument naming the accepted values.
Sensing SensingFromString(const std::string& name);

/// The charge amplifier of the seed paper (§2.1, eq. 1).
struct ChargeAmplifierSpec {
  double feedback_capacitance = 200e-9;  ///< C_f, F (seed paper)
  double feedback_resistance = 2e6;      ///< R_f, Ω (seed paper)
  double input_resistance = 1e3;         ///< R_i, Ω (docs/theory.md §10, A)
  double cable_capacitance = 0.1e-9;     ///< C_s, F (docs/theory.md §10, A)

  /// Field-by-field equality.
  bool operator==(const ChargeAmplifierSpec&) const = default;
};

/// Voltage-mode sensing: the DAQ's input resistance across the patch capacitance (paper §4).
struct VoltageModeSpec {
  double input_resistance = 1e6;  ///< R, Ω (A: a typical DAQ input resistance)

  /// Field-by-field equality.
  bool operator==(const VoltageModeSpec&) const = default;
};

/// The actuator amplifier (BD300): a gain and output limits. The limits are recorded for the
/// sampled-data experiment; the linear plant uses the gain only.
struct ActuatorAmplifierSpec {
  double gain = 101.0;        ///< k_a, V/V (BD300 datasheet)
  double output_min = 0.0;    ///< V (BD300 datasheet, per channel)
  double output_max = 300.0;  ///< V (BD300 datasheet, per channel)
  double patch_min = -100.0;  ///< V (P-876.SP1 datasheet)
  double patch_max = 400.0;   ///< V (P-876.SP1 datasheet)

  /// Field-by-field equality.
  bool operator==(const ActuatorAmplifierSpec&) const = default;
};

/// The electrical chain around the mechanical plant (docs/theory.md §3).
struct ElectricalSpec {
  Sensing sensing = Sensing::kChargeAmplifier;
  ChargeAmplifierSpec charge_amplifier;
  VoltageModeSpec voltage_mode;
  /// The patch capacitance C_p, F; unset: the ceramic's free capacitance (≈ 7.7 nF for the seed,
  /// docs/theory.md §10 quotes C_p ≈ 8 nF).
  std::optional<double> patch_capacitance;
  ActuatorAmplifierSpec actuator_amplifier;

  /// Field-by-field equality.
  bool operator==(const ElectricalSpec&) const = default;
};

/// The finite-element mesh: nodes at every laminate and ceramic edge, and elements no longer
/// than `max_element_length` (docs/theory.md §2).
struct MeshSpec {
  double max_element_length = 2.5e-3;  ///< m (docs/theory.md §2 default)

  /// Field-by-field equality.
  bool operator==(const MeshSpec&) const = default;
};

/// How many modes the reduced model keeps (docs/theory.md §2): `count` if set; otherwise every mode
/// below `cutoff_factor × frequency_of_interest_hz`, and at least `min_per_cell` per cell.
struct ModeSelection {
  std::optional<int> count;
  double cutoff_factor = 5.0;              ///< docs/theory.md §2
  int min_per_cell = 3;                    ///< docs/theory.md §2
  double frequency_of_interest_hz = 2000;  ///< the top of the analysis grid (docs/theory.md §10)

  /// Field-by-field equality.
  bool operator==(const ModeSelection&) const = default;
};

/// The largest per-cell coupling factor `cells.coupling` accepts: ten times the datasheet's
/// coupling is far outside any patch's tolerance (assumption) and catches a unit slip.
inline constexpr double kMaxCoupling = 10.0;

/// A complete metabeam.
struct BeamSpec {
  HostBeam beam;
  /// Cell (patch) centres along the beam, m, strictly increasing.
  std::vector<double> cell_centers;
  /// Per cell, a factor on the electromechanical coupling of its patch pair (project key
  /// `cells.coupling`): cell i's actuator load Θ_a and sensor row Θ_s are both scaled by it,
  /// so G_ij scales by coupling_i · coupling_j. Empty means 1 in every cell; 1 is a patch as
  /// its datasheet values give it, below 1 a weaker or partly debonded one (assumption: a
  /// patch's defect scales its coupling and leaves its stiffness and mass, docs/theory.md §2.4).
  std::vector<double> cell_coupling;
  PatchSpec patch;
  DampingSpec damping;
  ElectricalSpec electrical;
  MeshSpec mesh;
  ModeSelection modes;

  int num_cells() const { return static_cast<int>(cell_centers.size()); }
  /// The coupling factor of cell i (0-based): cell_coupling[i], or 1 when it is empty.
  double coupling(int i) const { return cell_coupling.empty() ? 1.0 : cell_coupling[i]; }

  /// The seed configuration (docs/theory.md §10): seven cells centred at 30 + 50 (i − 1) mm.
  static BeamSpec Seed();
  /// Centres first, first + pitch, …: `count` cells.
  static std::vector<double> UniformCenters(int count, double first, double pitch);

  /// Checks sizes, materials and placement: positive sizes, a ceramic inside its laminate, a
  /// laminate no wider than the beam, laminates clear of each other, of the clamp (x = 0) and of
  /// the tip (x = L), actuator and sensor on different faces.
  /// @throws SpecError naming the field (project-file key), the value and what was expected.
  void Validate() const;

  /// Field-by-field equality.
  bool operator==(const BeamSpec&) const = default;
};

/// A specification error: `field()` is the project-file key the message is about, e.g.
/// "patch.laminate.width_mm" or "cells.centers_mm[3]".
class SpecError : public std::invalid_argument {
 public:
  SpecError(std::string field, const std::string& message)
      : std::invalid_argument(message), field_(std::move(field)) {}
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

}  // namespace metabeam::beam
