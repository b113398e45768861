#include "metabeam/study/loop.h"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "metabeam/io/atomic_file.h"
#include "metabeam/io/transmissibility_csv.h"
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

void WriteTransmissibilityCsv(const lti::Plant& plant, const control::ControllerBank& bank,
                              const lti::FrequencyGrid& grid, int excitation, int k,
                              analysis::ClosedLoopMethod method, const std::string& path,
                              int piece) {
  if (piece < 1) {
    throw std::invalid_argument(
        fmt::format("WriteTransmissibilityCsv(): piece must be >= 1; got {}.", piece));
  }
  const int n = plant.num_cells();
  if (k < 0 || k >= n) {
    throw std::invalid_argument(fmt::format(
        "WriteTransmissibilityCsv(): the sensor must be a cell in 1…{}; got {}.", n, k + 1));
  }
  io::WriteFileWith(path, [&](const std::string& file) {
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(file.c_str(), "wb"), &std::fclose);
    if (!f) {
      throw std::runtime_error(fmt::format("cannot create '{}': {}.", file, std::strerror(errno)));
    }
    const auto put = [&](const std::string& text) {
      if (std::fwrite(text.data(), 1, text.size(), f.get()) != text.size()) {
        throw std::runtime_error(fmt::format("cannot write '{}': {}.", file, std::strerror(errno)));
      }
    };
    put(io::TransmissibilityCsvHeader());
    std::string rows;
    for (int start = 0; start < grid.size(); start += piece) {
      const int count = std::min(piece, grid.size() - start);
      const lti::FrequencyGrid part(grid.omega().segment(start, count));
      const lti::FrequencyResponse G = plant.LoopResponse(part);
      rows.clear();
      io::AppendTransmissibilityCsvRows(
          analysis::OpenLoopTransmissibility(G, excitation),
          analysis::ClosedLoopTransmissibility(G, bank, excitation, method), k, &rows);
      put(rows);
    }
    if (std::fclose(f.release()) != 0) {
      throw std::runtime_error(fmt::format("cannot write '{}': {}.", file, std::strerror(errno)));
    }
  });
}

}  // namespace metabeam::study
