#include "metabeam/beam/electrical.h"

#include <fmt/format.h>

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace metabeam::beam {
namespace {

void RequirePositive(const char* what, double value) {
  if (!(std::isfinite(value) && value > 0.0))
    throw std::invalid_argument(fmt::format("SensorFilter: {} must be > 0; got {}.", what, value));
}

void RequireNonNegative(const char* what, double value) {
  if (!(std::isfinite(value) && value >= 0.0))
    throw std::invalid_argument(fmt::format("SensorFilter: {} must be >= 0; got {}.", what, value));
}

}  // namespace

SensorFilter SensorFilter::ChargeAmplifier(const ChargeAmplifierSpec& spec,
                                           double patch_capacitance) {
  RequirePositive("the feedback capacitance C_f", spec.feedback_capacitance);
  RequirePositive("the feedback resistance R_f", spec.feedback_resistance);
  RequireNonNegative("the input resistance R_i", spec.input_resistance);
  RequireNonNegative("the cable capacitance C_s", spec.cable_capacitance);
  RequirePositive("the patch capacitance C_p", patch_capacitance);
  return SensorFilter(-1.0 / spec.feedback_capacitance,
                      spec.feedback_resistance * spec.feedback_capacitance,
                      spec.input_resistance * (patch_capacitance + spec.cable_capacitance));
}

SensorFilter SensorFilter::VoltageMode(const VoltageModeSpec& spec, double patch_capacitance) {
  RequirePositive("the input resistance R", spec.input_resistance);
  RequirePositive("the patch capacitance C_p", patch_capacitance);
  return SensorFilter(1.0 / patch_capacitance, spec.input_resistance * patch_capacitance, 0.0);
}

SensorFilter SensorFilter::Of(const ElectricalSpec& spec, double patch_capacitance) {
  return spec.sensing == Sensing::kChargeAmplifier
             ? ChargeAmplifier(spec.charge_amplifier, patch_capacitance)
             : VoltageMode(spec.voltage_mode, patch_capacitance);
}

std::complex<double> SensorFilter::Response(double omega) const {
  const std::complex<double> s(0.0, omega);
  return gain_ * tau_hp_ * s / ((tau_hp_ * s + 1.0) * (tau_lp_ * s + 1.0));
}

double SensorFilter::high_pass_corner_hz() const { return 1.0 / (2 * std::numbers::pi * tau_hp_); }

double SensorFilter::low_pass_corner_hz() const {
  return tau_lp_ > 0.0 ? 1.0 / (2 * std::numbers::pi * tau_lp_) : 0.0;
}

lti::StateSpace SensorFilter::ToStateSpace(const std::string& input,
                                           const std::string& output) const {
  if (tau_lp_ > 0.0) {
    Eigen::Matrix2d A;
    A << -1.0 / tau_lp_, 0.0, 1.0 / tau_hp_, -1.0 / tau_hp_;
    Eigen::Vector2d B(gain_ / tau_lp_, 0.0);
    Eigen::RowVector2d C(1.0, -1.0);
    return lti::StateSpace(A, B, C, Eigen::MatrixXd::Zero(1, 1), {input}, {output});
  }
  return lti::StateSpace(Eigen::MatrixXd::Constant(1, 1, -1.0 / tau_hp_),
                         Eigen::MatrixXd::Constant(1, 1, gain_ / tau_hp_),
                         Eigen::MatrixXd::Constant(1, 1, -1.0),
                         Eigen::MatrixXd::Constant(1, 1, gain_), {input}, {output});
}

double PatchCapacitance(const BeamSpec& spec) {
  return spec.electrical.patch_capacitance.value_or(spec.patch.ceramic.capacitance());
}

}  // namespace metabeam::beam
