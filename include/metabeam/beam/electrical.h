#pragma once
/// @file
/// The electrical chain around the mechanical plant (docs/theory.md §3): the sensor's charge
/// amplifier or voltage-mode input, and the actuator amplifier.

#include <complex>

#include "metabeam/beam/beam_spec.h"
#include "metabeam/lti/state_space.h"

namespace metabeam::beam {

/// The sensor filter from patch charge Q (C) to sensor voltage V (V). Both sensing modes have the
/// form H(s) = g · τ₁s/(τ₁s + 1) · 1/(τ₂s + 1):
///
/// | mode              | g (pass-band gain) | τ₁ (high-pass)  | τ₂ (low-pass)      |
/// |-------------------|--------------------|-----------------|--------------------|
/// | charge amplifier  | −1/C_f             | R_f C_f         | R_i (C_p + C_s)    |
/// | voltage mode      | 1/C_p              | R C_p           | 0 (none)           |
///
/// The charge amplifier is paper eq. 1, V/Q = −R_f s / ((R_f C_f s + 1)(R_i (C_p + C_s) s + 1)),
/// which is the same expression. Voltage mode is the patch capacitance across the DAQ's input
/// resistance, V/Q = R s/(R C_p s + 1) (paper §4).
class SensorFilter {
 public:
  /// @param patch_capacitance C_p, F.
  /// @throws std::invalid_argument if a value is not positive (R_i and C_s may be 0).
  static SensorFilter ChargeAmplifier(const ChargeAmplifierSpec& spec, double patch_capacitance);
  static SensorFilter VoltageMode(const VoltageModeSpec& spec, double patch_capacitance);
  /// The filter `spec.sensing` selects.
  static SensorFilter Of(const ElectricalSpec& spec, double patch_capacitance);

  /// The exact frequency response at ω (rad/s), from the closed form above.
  std::complex<double> Response(double omega) const;
  /// The pass-band gain g (V/C): −1/C_f for the charge amplifier, 1/C_p in voltage mode.
  double passband_gain() const { return gain_; }
  /// τ₁ and τ₂, s (τ₂ = 0: no low-pass pole).
  double high_pass_time_constant() const { return tau_hp_; }
  double low_pass_time_constant() const { return tau_lp_; }
  double high_pass_corner_hz() const;
  /// 0 if there is no low-pass pole.
  double low_pass_corner_hz() const;

  /// A realization with states in volts: a low-pass x₁' = (g Q − x₁)/τ₂, then the high-pass
  /// x₂' = (x₁ − x₂)/τ₁, V = x₁ − x₂ (one state if τ₂ = 0).
  lti::StateSpace ToStateSpace(const std::string& input = "Q",
                               const std::string& output = "V") const;

 private:
  SensorFilter(double gain, double tau_hp, double tau_lp)
      : gain_(gain), tau_hp_(tau_hp), tau_lp_(tau_lp) {}
  double gain_, tau_hp_, tau_lp_;
};

/// The patch capacitance of `spec`: the explicit value, else the ceramic's free capacitance.
double PatchCapacitance(const BeamSpec& spec);

}  // namespace metabeam::beam
