#include "metabeam/sysid/vector_fit.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "sysid/internal/vector_fit_core.h"

// The fit's entry points, its options and the names of its enums; the algorithm is in
// vector_fit_order.cc (the order), vector_fit_relocation.cc (one relocation, the residues) and
// pole_residue_model.cc (the realization).

namespace metabeam::sysid {
namespace {

// Square fits are loops (actuators = inputs, sensors = outputs); otherwise the leading
// min(p, m) channels pair up, because a Plant needs at least one cell.
lti::Plant MakePlant(const PoleResidueModel& model, lti::StateSpace realization) {
  const int p = model.num_outputs(), m = model.num_inputs(), k = std::min(p, m);
  lti::ChannelRoles roles;
  for (int i = 0; i < k; ++i) {
    roles.actuators.push_back(i);
    roles.sensors.push_back(i);
  }
  for (int j = k; j < m; ++j) roles.disturbances.push_back(j);
  for (int i = k; i < p; ++i) roles.performance.push_back(i);
  return lti::Plant(std::move(realization), roles);
}

// What stopped the automatic search, in words.
const char* StopPhrase(OrderStop stop) {
  switch (stop) {
    case OrderStop::kFixed:
      return "given";
    case OrderStop::kNoiseLevel:
      return "stopped at the noise level";
    case OrderStop::kPatience:
      return "stopped when more poles no longer helped";
    case OrderStop::kRoundOff:
      return "stopped at round-off";
    case OrderStop::kMaxOrder:
      return "stopped at the largest order allowed";
  }
  return "?";
}

std::string Message(const VectorFitReport& r, bool automatic, bool has_e) {
  std::string order = fmt::format("order {}", r.order);
  if (automatic && !r.tried_orders.empty()) {
    order += fmt::format(" (automatic: {}–{} tried, {})", r.tried_orders.front(),
                         r.tried_orders.back(), StopPhrase(r.order_stop));
  }
  std::string text = fmt::format(
      "{} after {} iteration(s); {}; worst RMS relative error {:.3g}, weighted {:.3g}",
      ToString(r.status), r.iterations, order, r.worst_rms_rel_error, r.weighted_rel_error);
  if (r.noise_level > 0.0) text += fmt::format("; noise level {:.3g}", r.noise_level);
  if (r.flipped_poles > 0) text += fmt::format("; {} unstable pole(s) flipped", r.flipped_poles);
  if (has_e) text += "; the plant leaves out the fitted s E term";
  return text + ".";
}

}  // namespace

const char* ToString(FitWeight weight) {
  switch (weight) {
    case FitWeight::kUniform:
      return "uniform";
    case FitWeight::kInverseMagnitude:
      return "inverse_magnitude";
    case FitWeight::kUser:
      return "user";
  }
  return "?";
}

FitWeight FitWeightFromString(const std::string& name) {
  for (FitWeight w : {FitWeight::kUniform, FitWeight::kInverseMagnitude, FitWeight::kUser})
    if (name == ToString(w)) return w;
  throw std::invalid_argument(fmt::format(
      "FitWeightFromString(): unknown weight \"{}\"; expected uniform, inverse_magnitude or "
      "user.",
      name));
}

const char* ToString(FitStatus status) {
  switch (status) {
    case FitStatus::kConverged:
      return "converged";
    case FitStatus::kMaxIterations:
      return "max_iterations";
    case FitStatus::kIllConditioned:
      return "ill_conditioned";
  }
  return "?";
}

FitStatus FitStatusFromString(const std::string& name) {
  for (FitStatus s : {FitStatus::kConverged, FitStatus::kMaxIterations, FitStatus::kIllConditioned})
    if (name == ToString(s)) return s;
  throw std::invalid_argument(fmt::format(
      "FitStatusFromString(): unknown status \"{}\"; expected converged, max_iterations or "
      "ill_conditioned.",
      name));
}

const char* ToString(OrderStop stop) {
  switch (stop) {
    case OrderStop::kFixed:
      return "fixed";
    case OrderStop::kNoiseLevel:
      return "noise_level";
    case OrderStop::kPatience:
      return "patience";
    case OrderStop::kRoundOff:
      return "round_off";
    case OrderStop::kMaxOrder:
      return "max_order";
  }
  return "?";
}

OrderStop OrderStopFromString(const std::string& name) {
  for (OrderStop s : {OrderStop::kFixed, OrderStop::kNoiseLevel, OrderStop::kPatience,
                      OrderStop::kRoundOff, OrderStop::kMaxOrder})
    if (name == ToString(s)) return s;
  throw std::invalid_argument(fmt::format(
      "OrderStopFromString(): unknown stop \"{}\"; expected fixed, noise_level, patience, "
      "round_off or max_order.",
      name));
}

void VectorFitOptions::Validate(int num_frequencies, int num_outputs, int num_inputs) const {
  constexpr const char* kWhere = "VectorFitOptions::Validate()";
  if (num_frequencies < 1 || num_outputs < 1 || num_inputs < 1) {
    throw std::invalid_argument(fmt::format(
        "{}: the response must have at least one frequency, output and input; got {} × {} × {}.",
        kWhere, num_frequencies, num_outputs, num_inputs));
  }
  if (order < 0) {
    throw std::invalid_argument(
        fmt::format("{}: order must be >= 0 (0 = automatic); got {}.", kWhere, order));
  }
  if (max_order < 1) {
    throw std::invalid_argument(
        fmt::format("{}: max_order must be >= 1; got {}.", kWhere, max_order));
  }
  const int extra = (fit_d ? 1 : 0) + (fit_e ? 1 : 0);
  if (order > 0 && order + extra > 2 * num_frequencies) {
    throw std::invalid_argument(fmt::format(
        "{}: order {} with {} constant term(s) has more unknowns per entry than the {} real "
        "equations of {} frequencies; use order <= {}.",
        kWhere, order, extra, 2 * num_frequencies, num_frequencies, 2 * num_frequencies - extra));
  }
  if (order == 0 && 1 + extra > 2 * num_frequencies) {
    throw std::invalid_argument(fmt::format(
        "{}: {} frequency(ies) are too few for an automatic order with fit_d and fit_e.", kWhere,
        num_frequencies));
  }
  if (iterations < 0) {
    throw std::invalid_argument(
        fmt::format("{}: iterations must be >= 0; got {}.", kWhere, iterations));
  }
  if (order_patience < 1) {
    throw std::invalid_argument(
        fmt::format("{}: order_patience must be >= 1; got {}.", kWhere, order_patience));
  }
  if (!(order_improvement > 0.0) || !(order_improvement < 1.0)) {
    throw std::invalid_argument(fmt::format("{}: order_improvement must lie in (0, 1); got {}.",
                                            kWhere, order_improvement));
  }
  if (!(order_tolerance >= 0.0) || !std::isfinite(order_tolerance)) {
    throw std::invalid_argument(fmt::format("{}: order_tolerance must be finite and >= 0; got {}.",
                                            kWhere, order_tolerance));
  }
  if (!(realization_growth >= 0.0) || !std::isfinite(realization_growth)) {
    throw std::invalid_argument(fmt::format(
        "{}: realization_growth must be finite and >= 0; got {}.", kWhere, realization_growth));
  }
  if (!(tolerance > 0.0) || !(tolerance < 1.0)) {
    throw std::invalid_argument(
        fmt::format("{}: tolerance must lie in (0, 1); got {}.", kWhere, tolerance));
  }
  if (weight == FitWeight::kUser) {
    if (user_weights.rows() != num_frequencies ||
        user_weights.cols() != static_cast<Eigen::Index>(num_outputs) * num_inputs) {
      throw std::invalid_argument(fmt::format(
          "{}: user_weights must be F × (p·m) = {} × {} for weight = user; got {} × {}.", kWhere,
          num_frequencies, num_outputs * num_inputs, user_weights.rows(), user_weights.cols()));
    }
    for (Eigen::Index c = 0; c < user_weights.cols(); ++c) {
      for (Eigen::Index k = 0; k < user_weights.rows(); ++k) {
        const double w = user_weights(k, c);
        if (!std::isfinite(w) || w < 0.0) {
          throw std::invalid_argument(fmt::format(
              "{}: user_weights({}, {}) must be finite and >= 0; got {}.", kWhere, k, c, w));
        }
      }
      if (!(user_weights.col(c).maxCoeff() > 0.0)) {
        throw std::invalid_argument(fmt::format(
            "{}: user_weights column {} (entry ({}, {})) is all zero; every entry needs a "
            "positive weight.",
            kWhere, c, c % num_outputs, c / num_outputs));
      }
    }
  } else if (user_weights.size() > 0) {
    throw std::invalid_argument(
        fmt::format("{}: user_weights is set ({} × {}) but weight is {}; set weight = user.",
                    kWhere, user_weights.rows(), user_weights.cols(), ToString(weight)));
  }
  if (symmetric && num_outputs != num_inputs) {
    throw std::invalid_argument(
        fmt::format("{}: symmetric needs a square response (p = m); got {} outputs × {} inputs.",
                    kWhere, num_outputs, num_inputs));
  }
}

VectorFitResult VectorFit(const lti::FrequencyResponse& G, const VectorFitOptions& options) {
  const internal::Problem pb = internal::MakeProblem(G, options);
  const bool automatic = options.order == 0;
  const internal::NoiseEstimate noise = internal::EstimateNoise(pb);
  internal::OrderFit chosen = automatic ? internal::FitAutomaticOrder(pb, noise, options)
                                        : internal::FitOrder(pb, options.order, options);
  chosen.report.noise_level = noise.weighted;
  const bool has_e = chosen.model.E.cwiseAbs().maxCoeff() > 0.0;
  chosen.report.message = Message(chosen.report, automatic, has_e);
  lti::Plant plant = MakePlant(
      chosen.model,
      internal::ChooseRealization(chosen.model, G, options.realization_growth, chosen.report));
  return VectorFitResult{std::move(plant), std::move(chosen.model), std::move(chosen.report)};
}

VectorFitResult VectorFit(const lti::FrfMatrix& measured, const VectorFitOptions& options) {
  measured.Validate();
  if (measured.function != lti::FunctionType::kFrf &&
      measured.function != lti::FunctionType::kTransmissibility) {
    throw std::invalid_argument(
        fmt::format("VectorFit(): measured.function must be frf or transmissibility; got {}.",
                    lti::ToString(measured.function)));
  }
  return VectorFit(measured.response, options);
}

}  // namespace metabeam::sysid
