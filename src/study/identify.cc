#include "metabeam/study/identify.h"

#include <chrono>
#include <utility>

#include "metabeam/io/frf_file.h"
#include "metabeam/study/json.h"

namespace metabeam::study {

using nlohmann::json;

Measurement ReadMeasurement(const std::string& path, const std::vector<std::string>& outputs,
                            const std::vector<std::string>& inputs) {
  Measurement out;
  out.matrix = io::SelectChannels(io::ReadFrfFile(path, &out.notes), outputs, inputs);
  return out;
}

Identification IdentifyPlant(const io::FrfMatrix& m, const sysid::VectorFitOptions& options) {
  options.Validate(m.response.num_frequencies(), m.response.num_outputs(), m.response.num_inputs());
  const auto start = std::chrono::steady_clock::now();
  sysid::VectorFitResult fit = sysid::VectorFit(m, options);
  lti::Plant plant = fit.plant;
  Identification out{std::move(fit), std::move(plant), std::nullopt, 0.0, {}};
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const Eigen::VectorXd f = m.response.grid().hz();
  const sysid::VectorFitReport& rep = out.fit.report;
  for (Eigen::Index k = 0; k < rep.poles.size(); ++k) {
    if (rep.poles(k).imag() < 0.0) continue;
    const double fk = rep.pole_frequency_hz(k);
    if (fk < f(0) || fk > f(f.size() - 1)) continue;
    out.poles_in_band.emplace_back(fk, rep.pole_damping(k));
  }
  if (m.outputs.size() == m.inputs.size()) {
    out.quasi_static =
        sysid::EstimatePlateauGain(out.plant, out.fit.report.poles, f(0), f(f.size() - 1));
    if (out.quasi_static && out.quasi_static->needed)
      out.plant = out.plant.WithQuasiStaticGain(out.quasi_static->gain);
  }
  return out;
}

json IdentifyJson(const sysid::VectorFitReport& r) {
  json j;
  j["order"] = r.order;
  j["iterations"] = r.iterations;
  j["converged"] = r.converged();
  j["status"] = sysid::ToString(r.status);
  j["flipped_poles"] = r.flipped_poles;
  j["worst_rms_rel_error"] = r.worst_rms_rel_error;
  j["poles"] = PolesJson(r.poles);
  j["pole_frequency_hz"] = VectorJson(r.pole_frequency_hz);
  j["pole_damping"] = VectorJson(r.pole_damping);
  j["rms_rel_error"] = MatrixRowsJson(r.rms_rel_error);
  j["weighted_rel_error"] = r.weighted_rel_error;
  j["noise_level"] = r.noise_level;
  j["order_stop"] = sysid::ToString(r.order_stop);
  j["tried_orders"] = r.tried_orders;
  j["tried_errors"] = r.tried_errors;
  j["tried_weighted_errors"] = r.tried_weighted_errors;
  j["realized_states"] = r.realized_states;
  j["rank_tolerance"] = r.rank_tolerance;
  j["realized_worst_rms_rel_error"] = r.realized_worst_rms_rel_error;
  j["message"] = r.message;
  return j;
}

}  // namespace metabeam::study
