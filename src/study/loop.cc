#include "metabeam/study/loop.h"

#include "metabeam/lti/frequency_response.h"
#include "metabeam/study/json.h"

namespace metabeam::study {

using nlohmann::json;

LoopStability AnalyzeLoop(const lti::Plant& plant, const control::ControllerBank& bank) {
  return {control::AnalyzeStability(plant, bank), control::FindGainLimit(plant, bank)};
}

json StabilityJson(const LoopStability& loop) {
  const control::GainLimit& limit = loop.limit;
  json j;
  j["stable"] = loop.stability.stable;
  j["gain_limit_status"] = control::ToString(limit.status);
  j["gain_scale_limit"] = GainScaleJson(limit);
  j["gain_limit"] = limit.status == control::GainLimitStatus::kFound && limit.identical_gains
                        ? json(limit.gain_limit)
                        : json(nullptr);
  j["qs_gain"] = VectorJson(limit.qs_gain);
  j["qs_limit"] = VectorJson(limit.qs_limit);
  j["poles"] = PolesJson(loop.stability.poles);
  j["unstable_poles"] = json::array();
  for (const auto& p : loop.stability.unstable_poles)
    j["unstable_poles"].push_back({p.real(), p.imag()});
  return j;
}

TransmissibilityResult ComputeTransmissibility(const lti::Plant& plant,
                                               const control::ControllerBank& bank,
                                               const lti::FrequencyGrid& grid, int excitation,
                                               analysis::ClosedLoopMethod method) {
  TransmissibilityResult r;
  r.loop = AnalyzeLoop(plant, bank);
  if (!r.loop.stability.stable) {
    r.status = TransmissibilityStatus::kUnstable;
    return r;
  }
  const lti::FrequencyResponse G = plant.LoopResponse(grid);
  r.open_loop = analysis::OpenLoopTransmissibility(G, excitation);
  r.closed_loop = analysis::ClosedLoopTransmissibility(G, bank, excitation, method);
  r.status = TransmissibilityStatus::kComputed;
  return r;
}

}  // namespace metabeam::study
