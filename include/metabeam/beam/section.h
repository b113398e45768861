#pragma once
/// @file
/// Layered beam cross-sections (docs/theory.md §2): bending stiffness and mass per length.

#include <vector>

#include "metabeam/beam/beam_spec.h"

namespace metabeam::beam {

/// One homogeneous layer of a cross-section, between heights z_bottom < z_top (m, from the
/// beam's mid-plane).
struct Layer {
  double youngs_modulus;   ///< Pa
  double density;          ///< kg/m³
  double width;            ///< m
  double z_bottom, z_top;  ///< m
};

/// The properties of a cross-section for Euler–Bernoulli bending.
struct SectionProperties {
  double EI = 0.0;            ///< bending stiffness about the neutral axis, N·m²
  double rhoA = 0.0;          ///< mass per length, kg/m
  double neutral_axis = 0.0;  ///< height of the neutral axis above the mid-plane, m
};

/// EI = Σ E_k b_k ((z_top − z_na)³ − (z_bot − z_na)³)/3 and ρA = Σ ρ_k b_k (z_top − z_bot), with
/// the neutral axis z_na = Σ E_k b_k (z_top² − z_bot²)/2 / Σ E_k b_k (z_top − z_bot).
/// @throws std::invalid_argument if a layer has z_top <= z_bottom, a negative property, or the
///         section has no stiffness.
SectionProperties SectionOf(const std::vector<Layer>& layers);

/// The three cross-sections of a metabeam and the ceramic mid-plane heights.
struct PatchSections {
  SectionProperties bare;      ///< the host beam alone
  SectionProperties laminate;  ///< beam + laminate (and bond) on both faces, outside the ceramic
  SectionProperties ceramic;   ///< beam + laminate + ceramic on both faces (EI_p)
  /// Height z_m of the actuator's and the sensor's ceramic mid-plane above the neutral axis of
  /// the ceramic section, m (positive on the top face).
  double actuator_z = 0.0, sensor_z = 0.0;
};

/// The layer stacks of `spec`: on each face, the bond (laminate footprint), then the laminate,
/// with the ceramic embedded `ceramic.offset` above the bonded face of the laminate and centred
/// across it (the laminate fills the width beside the ceramic).
PatchSections PatchSectionsOf(const BeamSpec& spec);

/// The layers of the host beam alone.
std::vector<Layer> BareLayers(const HostBeam& beam);
/// The layers of a patch on one face (`sign` = +1 top, −1 bottom); `with_ceramic` selects the
/// stack over the ceramic or beside it along the beam.
std::vector<Layer> PatchLayers(const BeamSpec& spec, double sign, bool with_ceramic);

}  // namespace metabeam::beam
