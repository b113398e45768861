#include "metabeam/beam/beam_spec.h"

#include <fmt/format.h>

#include <cmath>

namespace metabeam::beam {
namespace {

constexpr double kVacuumPermittivity = 8.8541878128e-12;  // F/m (CODATA 2018)
constexpr double kMm = 1e-3;

[[noreturn]] void Fail(const std::string& field, const std::string& what) {
  throw SpecError(field, fmt::format("{} {}", field, what));
}

// A length in metres, checked and reported in millimetres as the project file gives it.
void PositiveLength(const std::string& field, double metres) {
  if (!(std::isfinite(metres) && metres > 0.0))
    Fail(field, fmt::format("must be > 0; got {:.6g}.", metres / kMm));
}

void Positive(const std::string& field, double value, double file_unit = 1.0) {
  if (!(std::isfinite(value) && value > 0.0))
    Fail(field, fmt::format("must be > 0; got {:.6g}.", value / file_unit));
}

void NonNegative(const std::string& field, double value, double file_unit = 1.0) {
  if (!(std::isfinite(value) && value >= 0.0))
    Fail(field, fmt::format("must be >= 0; got {:.6g}.", value / file_unit));
}

}  // namespace

const char* ToString(Face face) { return face == Face::kTop ? "top" : "bottom"; }

Face FaceFromString(const std::string& name) {
  if (name == "top") return Face::kTop;
  if (name == "bottom") return Face::kBottom;
  throw std::invalid_argument(
      fmt::format("a face must be \"top\" or \"bottom\"; got \"{}\".", name));
}

const char* ToString(Sensing sensing) {
  return sensing == Sensing::kChargeAmplifier ? "charge_amplifier" : "voltage";
}

Sensing SensingFromString(const std::string& name) {
  if (name == "charge_amplifier") return Sensing::kChargeAmplifier;
  if (name == "voltage") return Sensing::kVoltage;
  throw std::invalid_argument(
      fmt::format("a sensing mode must be \"charge_amplifier\" or \"voltage\"; got \"{}\".", name));
}

double Ceramic::capacitance() const {
  return relative_permittivity * kVacuumPermittivity * length * width / thickness;
}

std::vector<double> BeamSpec::UniformCenters(int count, double first, double pitch) {
  std::vector<double> centers;
  for (int i = 0; i < count; ++i) centers.push_back(first + pitch * i);
  return centers;
}

BeamSpec BeamSpec::Seed() {
  BeamSpec spec;
  spec.cell_centers = UniformCenters(7, 0.030, 0.050);
  return spec;
}

void BeamSpec::Validate() const {
  PositiveLength("beam.length_mm", beam.length);
  PositiveLength("beam.width_mm", beam.width);
  PositiveLength("beam.thickness_mm", beam.thickness);
  Positive("beam.youngs_modulus_gpa", beam.youngs_modulus, 1e9);
  Positive("beam.density_kg_m3", beam.density);

  const Laminate& lam = patch.laminate;
  const Ceramic& cer = patch.ceramic;
  PositiveLength("patch.laminate.length_mm", lam.length);
  PositiveLength("patch.laminate.width_mm", lam.width);
  PositiveLength("patch.laminate.thickness_mm", lam.thickness);
  NonNegative("patch.laminate.youngs_modulus_gpa", lam.youngs_modulus, 1e9);
  NonNegative("patch.laminate.density_kg_m3", lam.density);
  PositiveLength("patch.ceramic.length_mm", cer.length);
  PositiveLength("patch.ceramic.width_mm", cer.width);
  PositiveLength("patch.ceramic.thickness_mm", cer.thickness);
  NonNegative("patch.ceramic.offset_mm", cer.offset, kMm);
  if (!(std::isfinite(cer.d31) && cer.d31 != 0.0))
    Fail("patch.ceramic.d31_c_per_n", fmt::format("must be a nonzero number; got {}.", cer.d31));
  Positive("patch.ceramic.s11e_m2_per_n", cer.s11e);
  Positive("patch.ceramic.relative_permittivity", cer.relative_permittivity);
  NonNegative("patch.ceramic.density_kg_m3", cer.density);
  NonNegative("patch.bond.thickness_mm", patch.bond.thickness, kMm);
  NonNegative("patch.bond.youngs_modulus_gpa", patch.bond.youngs_modulus, 1e9);
  NonNegative("patch.bond.density_kg_m3", patch.bond.density);
  if (patch.bond.thickness > 0.0 && !(patch.bond.youngs_modulus > 0.0)) {
    Fail(
        "patch.bond.youngs_modulus_gpa",
        fmt::format("must be > 0 for a bond layer of patch.bond.thickness_mm = {:.6g}; got {:.6g}.",
                    patch.bond.thickness / kMm, patch.bond.youngs_modulus / 1e9));
  }

  if (lam.width > beam.width) {
    Fail("patch.laminate.width_mm",
         fmt::format("must be <= beam.width_mm ({}): a patch wider than the beam; got {}.",
                     beam.width / kMm, lam.width / kMm));
  }
  if (cer.length > lam.length) {
    Fail("patch.ceramic.length_mm", fmt::format("must be <= patch.laminate.length_mm ({}); got {}.",
                                                lam.length / kMm, cer.length / kMm));
  }
  if (cer.width > lam.width) {
    Fail("patch.ceramic.width_mm", fmt::format("must be <= patch.laminate.width_mm ({}); got {}.",
                                               lam.width / kMm, cer.width / kMm));
  }
  if (cer.offset + cer.thickness > lam.thickness) {
    Fail("patch.ceramic.offset_mm",
         fmt::format("plus patch.ceramic.thickness_mm ({}) must be <= "
                     "patch.laminate.thickness_mm ({}); got offset {}.",
                     cer.thickness / kMm, lam.thickness / kMm, cer.offset / kMm));
  }
  if (patch.actuator_face == patch.sensor_face) {
    Fail("patch.sensor_face",
         "must differ from patch.actuator_face: each cell carries its actuator on one face and "
         "its sensor on the other.");
  }

  if (cell_centers.empty()) Fail("cells.count", "must be >= 1; got 0 cells.");
  const double half = lam.length / 2;
  // Edges closer than this coincide (the mesh merges them too), so a laminate flush with the tip
  // or touching its neighbour is not rejected for the rounding of c ± half.
  const double touch = 1e-9 * beam.length;
  for (size_t i = 0; i < cell_centers.size(); ++i) {
    const std::string field = fmt::format("cells.centers_mm[{}]", i);
    const double c = cell_centers[i];
    if (!std::isfinite(c)) Fail(field, fmt::format("must be finite; got {}.", c));
    if (c - half < 0.0) {
      Fail(field,
           fmt::format("puts the laminate of cell {} over the clamp: it spans [{:.6g}, {:.6g}] mm "
                       "and must start at x >= 0.",
                       i + 1, (c - half) / kMm, (c + half) / kMm));
    }
    if (c + half > beam.length + touch) {
      Fail(field,
           fmt::format("puts the laminate of cell {} past the tip: it spans [{:.6g}, {:.6g}] mm "
                       "and must end at x <= beam.length_mm ({:.6g}).",
                       i + 1, (c - half) / kMm, (c + half) / kMm, beam.length / kMm));
    }
    if (i > 0 && c - half < cell_centers[i - 1] + half - touch) {
      Fail(field, fmt::format("overlaps cell {}: laminates of cells {} and {} span [{:.6g}, "
                              "{:.6g}] and [{:.6g}, {:.6g}] "
                              "mm; centres must be increasing and at least "
                              "patch.laminate.length_mm ({:.6g}) apart.",
                              i, i, i + 1, (cell_centers[i - 1] - half) / kMm,
                              (cell_centers[i - 1] + half) / kMm, (c - half) / kMm,
                              (c + half) / kMm, lam.length / kMm));
    }
  }

  if (!cell_coupling.empty() && cell_coupling.size() != cell_centers.size()) {
    Fail("cells.coupling", fmt::format("must have one entry per cell ({}); got {}.",
                                       cell_centers.size(), cell_coupling.size()));
  }
  for (size_t i = 0; i < cell_coupling.size(); ++i) {
    const double k = cell_coupling[i];
    if (!(std::isfinite(k) && k > 0.0 && k <= kMaxCoupling)) {
      Fail(fmt::format("cells.coupling[{}]", i),
           fmt::format("must be in (0, {:g}] (1: the patch as its datasheet gives it); got {}.",
                       kMaxCoupling, k));
    }
  }

  Positive("damping.zeta", damping.zeta);
  if (damping.zeta >= 1.0)
    Fail("damping.zeta", fmt::format("must be < 1 (an underdamped mode); got {}.", damping.zeta));
  for (size_t k = 0; k < damping.per_mode.size(); ++k) {
    const auto& [mode, zeta] = damping.per_mode[k];
    const std::string field = fmt::format("damping.modes[{}]", k);
    if (mode < 1) Fail(field, fmt::format("mode must be >= 1; got {}.", mode));
    if (!(zeta > 0.0 && zeta < 1.0))
      Fail(field, fmt::format("zeta must be in (0, 1); got {}.", zeta));
  }

  const ChargeAmplifierSpec& ca = electrical.charge_amplifier;
  Positive("electrical.charge_amplifier.feedback_capacitance_nf", ca.feedback_capacitance, 1e-9);
  Positive("electrical.charge_amplifier.feedback_resistance_mohm", ca.feedback_resistance, 1e6);
  NonNegative("electrical.charge_amplifier.input_resistance_kohm", ca.input_resistance, 1e3);
  NonNegative("electrical.charge_amplifier.cable_capacitance_nf", ca.cable_capacitance, 1e-9);
  Positive("electrical.voltage_mode.input_resistance_mohm",
           electrical.voltage_mode.input_resistance, 1e6);
  if (electrical.patch_capacitance)
    Positive("electrical.patch_capacitance_nf", *electrical.patch_capacitance, 1e-9);
  const ActuatorAmplifierSpec& amp = electrical.actuator_amplifier;
  if (!(std::isfinite(amp.gain) && amp.gain != 0.0)) {
    Fail("electrical.actuator_amplifier.gain",
         fmt::format("must be a nonzero number; got {}.", amp.gain));
  }
  if (!(amp.output_max > amp.output_min)) {
    Fail("electrical.actuator_amplifier.output_max_v",
         fmt::format("must be > output_min_v ({}); got {}.", amp.output_min, amp.output_max));
  }
  if (!(amp.patch_max > amp.patch_min)) {
    Fail("electrical.actuator_amplifier.patch_max_v",
         fmt::format("must be > patch_min_v ({}); got {}.", amp.patch_min, amp.patch_max));
  }

  PositiveLength("mesh.max_element_mm", mesh.max_element_length);
  if (beam.length / mesh.max_element_length > 1e6) {
    Fail("mesh.max_element_mm",
         fmt::format("gives more than a million elements over {} mm; got {}.", beam.length / kMm,
                     mesh.max_element_length / kMm));
  }
  if (modes.count && *modes.count < 1)
    Fail("modes.count", fmt::format("must be >= 1; got {}.", *modes.count));
  Positive("modes.cutoff_factor", modes.cutoff_factor);
  if (modes.min_per_cell < 0)
    Fail("modes.min_per_cell", fmt::format("must be >= 0; got {}.", modes.min_per_cell));
  Positive("analysis.f_stop_hz", modes.frequency_of_interest_hz);
}

}  // namespace metabeam::beam
