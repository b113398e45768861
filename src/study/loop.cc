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
#include "metabeam/study/identify.h"
#include "metabeam/study/json.h"
#include "metabeam/sysid/quasi_static.h"

namespace metabeam::study {

using nlohmann::json;

LoopStability AnalyzeLoop(const control::LoopPlant& plant, const control::ControllerBank& bank) {
  return {control::AnalyzeStability(plant, bank), control::FindGainLimit(plant, bank)};
}

json StabilityJson(const LoopStability& loop) {
  const control::GainLimit& limit = loop.limit;
  json j;
  j["stable"] = loop.stability.stable;
  j["status"] = !loop.stability.decided ? "insufficient_data"
                : loop.stability.stable ? "stable"
                                        : "unstable";
  j["method"] = loop.stability.method;
  if (!loop.stability.reason.empty()) j["reason"] = loop.stability.reason;
  j["gain_limit_status"] = control::ToString(limit.status);
  j["crossing_hz"] =
      limit.status == control::GainLimitStatus::kFound ? json(limit.crossing_hz) : json(nullptr);
  if (!limit.reason.empty()) j["gain_limit_reason"] = limit.reason;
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

TransmissibilityResult ComputeTransmissibility(const control::LoopPlant& plant,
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

MeasuredLoop ReadMeasuredLoop(const std::string& path, const std::vector<std::string>& sensors,
                              const std::vector<std::string>& actuators,
                              const control::NyquistOptions& options) {
  Measurement m;
  try {
    m = ReadMeasurement(path, sensors, actuators);
  } catch (const std::invalid_argument& e) {
    // The channel selection's messages name the channel; the readers' name the file too.
    const std::string what = e.what();
    if (what.find(path) != std::string::npos) throw;
    throw std::invalid_argument(fmt::format("{}: {}", path, what));
  }
  CheckSquareLoop(m.matrix, path, !sensors.empty() && !actuators.empty());
  MeasuredLoop loop = MeasuredLoopFrom(std::move(m.matrix), path, options);
  std::vector<std::string> notes;
  for (const std::string& note : m.notes) notes.push_back(fmt::format("{}: {}", path, note));
  notes.insert(notes.end(), loop.notes.begin(), loop.notes.end());
  loop.notes = std::move(notes);
  return loop;
}

void CheckSquareLoop(const io::FrfMatrix& matrix, const std::string& source, bool channels_named) {
  const size_t p = matrix.outputs.size(), q = matrix.inputs.size();
  if (p == q) return;
  throw std::invalid_argument(fmt::format(
      "{}: the loop needs one sensor per actuator (one pair per cell); the data have {} "
      "outputs and {} inputs{}.",
      source, p, q, channels_named ? "" : "; name them in cell order (sensors and actuators)"));
}

MeasuredLoop MeasuredLoopFrom(io::FrfMatrix matrix, const std::string& source,
                              const control::NyquistOptions& options) {
  CheckSquareLoop(matrix, source);
  const sysid::QuasiStaticEstimate qs =
      sysid::EstimateMeasuredQuasiStaticGain(matrix.response, source);
  std::vector<std::string> notes{fmt::format("{}: {}", source, qs.message)};
  return {control::LoopPlant::Measured(std::move(matrix.response), qs.gain, options, source),
          std::move(notes)};
}

void WriteTransmissibilityCsv(const control::LoopPlant& plant, const control::ControllerBank& bank,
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
    if (plant.measured()) {
      const lti::FrequencyResponse G = plant.LoopResponse(grid);
      io::AppendTransmissibilityCsvRows(
          analysis::OpenLoopTransmissibility(G, excitation),
          analysis::ClosedLoopTransmissibility(G, bank, excitation, method), k, &rows);
      put(rows);
      rows.clear();
    }
    for (int start = 0; !plant.measured() && start < grid.size(); start += piece) {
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
