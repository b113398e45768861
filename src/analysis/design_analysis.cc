#include "metabeam/analysis/design_analysis.h"

#include <fmt/format.h>

#include <stdexcept>

namespace metabeam::analysis {

DesignAnalysis AnalyzeDesign(const control::LoopPlant& plant, const control::ControllerBank& bank,
                             const DesignAnalysisOptions& options) {
  if (options.excitation < 0 || options.excitation >= plant.num_cells()) {
    throw std::invalid_argument(
        fmt::format("AnalyzeDesign(): excitation must be a cell in 1…{}; got {}.",
                    plant.num_cells(), options.excitation + 1));
  }
  if (options.excitation == plant.num_cells() - 1) {
    throw std::invalid_argument(fmt::format(
        "AnalyzeDesign(): the end-to-end ratio x_n/x_j needs an excited cell other than the last "
        "({}); got {}.",
        plant.num_cells(), options.excitation + 1));
  }
  DesignAnalysis out;
  out.stability = control::AnalyzeStability(plant, bank);
  out.limit = control::FindGainLimit(plant, bank);
  if (!out.stability.stable) return out;
  const lti::FrequencyResponse G = plant.LoopResponse(options.grid);
  out.open_loop = OpenLoopTransmissibility(G, options.excitation);
  out.closed_loop = ClosedLoopTransmissibility(G, bank, options.excitation);
  out.attenuation_db = AttenuationDb(out.open_loop.EndToEnd(), out.closed_loop.EndToEnd());
  out.summary =
      SummarizeAttenuation(options.grid, out.attenuation_db, options.fc_hz, options.window_lo,
                           options.window_hi, options.band_lo, options.band_hi);
  out.has_response = true;
  return out;
}

}  // namespace metabeam::analysis
