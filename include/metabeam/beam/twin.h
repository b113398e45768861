#pragma once
/// @file
/// The digital twin: the FE model of a metabeam reduced to modes, with its electrical chain, as
/// a Plant (docs/theory.md §2–3).

#include <Eigen/Dense>

#include "metabeam/beam/beam_spec.h"
#include "metabeam/beam/electrical.h"
#include "metabeam/beam/section.h"
#include "metabeam/lti/modal_state_space.h"
#include "metabeam/lti/plant.h"

namespace metabeam::beam {

/// A built metabeam model.
///
/// `plant` has inputs `Va1..Van` (actuator amplifier commands, V) and `a_base` (base
/// acceleration, m/s²), and outputs `Vs1..Vsn` (sensor voltages, V), `w_tip` (tip displacement
/// relative to the clamp, m) and `a_tip` (absolute tip acceleration, m/s²). Its roles: cell i's
/// actuator Va_i and sensor Vs_i; disturbance a_base; performance w_tip and a_tip.
///
/// The plant is a modal core (the mechanics, mass-normalized modes with modal damping and the
/// static correction D_stat = O (K⁻¹ − Φ Ω⁻² Φᵀ) F of every displacement-type pair) in series
/// with the actuator amplifier gain on each Va_i and the sensor filter on each Vs_i, and it
/// declares the quasi-static gain G^qs = g_s · Θ_sᵀ K⁻¹ Θ_a · k_a (docs/theory.md §3).
///
/// The tip acceleration is s² w_tip of the kept modes plus a_base; its feedthrough is the kept
/// modes' Σ φ_tip,r b_rᵀ. The static correction of w_tip has no counterpart in a_tip (s² D_stat
/// is not proper; it is negligible below the truncated modes).
struct Twin {
  BeamSpec spec;
  PatchSections sections;
  int num_nodes = 0, num_dofs = 0;
  /// The mechanics alone: inputs `Vp1..Vpn` (ceramic volts) and `a_base`, outputs `Q1..Qn`
  /// (sensor charge, C), `w_tip` and `a_tip`.
  lti::ModalStateSpace mechanical;
  lti::Plant plant;
  SensorFilter sensor;
  double actuator_gain = 0.0;      ///< k_a, V/V
  double patch_capacitance = 0.0;  ///< C_p, F
  Eigen::VectorXd frequencies_hz;  ///< natural frequencies of the kept modes
  Eigen::VectorXd damping;         ///< their damping ratios
  /// modes × cells: φ_r(θ at the ceramic's end) − φ_r(θ at its start), the slope difference
  /// each mass-normalized mode imposes on each cell's ceramic (rad/√kg).
  Eigen::MatrixXd slope_difference;
  /// n×n Θ_sᵀ K⁻¹ Θ_a: the exact static charge per ceramic volt (C/V).
  Eigen::MatrixXd mechanical_static_gain;
  /// n×n quasi-static loop gain G^qs (V/V), what the plant declares.
  Eigen::MatrixXd quasi_static_gain;
  /// Things the user may not expect, e.g. a damping override for a mode that is not kept.
  std::vector<std::string> notes;
  /// The mesh's node positions x along the beam from the clamp (m), node 0 at the clamp.
  Eigen::VectorXd node_x;
  /// nodes × modes: each mass-normalized mode's transverse displacement w at each node
  /// (m/√kg; 0 at the clamp). The sign of a mode is the eigensolver's.
  Eigen::MatrixXd mode_shapes;
};

/// How many modes `spec` keeps (ModeSelection): modes.count if set, else the number of
/// eigenvalues below (cutoff_factor · 2π f_interest)² by a Sturm count of K − σM, raised to
/// min_per_cell · n and capped at the number of DOFs.
/// @throws SpecError if modes.count exceeds the number of DOFs of the mesh.
int SelectedModeCount(const BeamSpec& spec);

/// The largest residual bound on the relative error of a mode's ω² (ModalBasis::relative_error)
/// that BuildTwin accepts: frequencies certain to about 1e-4 (docs/theory.md §2.10).
inline constexpr double kModeAccuracy = 2e-4;

/// Builds the twin of `spec`.
/// @throws SpecError if the spec is invalid, or naming mesh.max_element_mm if the elements are so
///         short that the eigensolution cannot be certified to kModeAccuracy.
Twin BuildTwin(const BeamSpec& spec);

}  // namespace metabeam::beam
