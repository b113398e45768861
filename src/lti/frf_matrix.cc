#include "metabeam/lti/frf_matrix.h"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

namespace metabeam::lti {
namespace {

constexpr struct {
  FunctionType type;
  const char* name;
} kNames[] = {
    {FunctionType::kFrf, "frf"},
    {FunctionType::kTransmissibility, "transmissibility"},
    {FunctionType::kCrossSpectrum, "cross_spectrum"},
    {FunctionType::kAutoSpectrum, "auto_spectrum"},
    {FunctionType::kPsd, "psd"},
    {FunctionType::kCoherence, "coherence"},
    {FunctionType::kTimeResponse, "time_response"},
};

}  // namespace

const char* ToString(FunctionType type) {
  for (const auto& n : kNames) {
    if (n.type == type) return n.name;
  }
  return "frf";
}

FunctionType FunctionTypeFromString(const std::string& name) {
  std::string list;
  for (const auto& n : kNames) {
    if (name == n.name) return n.type;
    list += fmt::format("{}\"{}\"", list.empty() ? "" : ", ", n.name);
  }
  throw std::invalid_argument(
      fmt::format("function type must be one of {}; got \"{}\".", list, name));
}

void FrfMatrix::Validate() const {
  const int p = response.num_outputs(), m = response.num_inputs(), F = response.num_frequencies();
  if (static_cast<int>(outputs.size()) != p || static_cast<int>(inputs.size()) != m) {
    throw std::invalid_argument(
        fmt::format("FrfMatrix: {} outputs and {} inputs are named for a {}×{} response.",
                    outputs.size(), inputs.size(), p, m));
  }
  const Eigen::VectorXd f = response.grid().hz();
  for (int k = 0; k < F; ++k) {
    if (!std::isfinite(f(k)) || (k > 0 && !(f(k) > f(k - 1)))) {
      throw std::invalid_argument(fmt::format(
          "FrfMatrix: the abscissa must be finite and strictly increasing; point {} is {} after "
          "{}.",
          k + 1, f(k), k > 0 ? f(k - 1) : 0.0));
    }
    for (int i = 0; i < p; ++i) {
      for (int j = 0; j < m; ++j) {
        const std::complex<double> v = response(k, i, j);
        if (!std::isfinite(v.real()) || !std::isfinite(v.imag())) {
          throw std::invalid_argument(
              fmt::format("FrfMatrix: entry ({}, {}) at {} Hz is not finite.", i + 1, j + 1, f(k)));
        }
      }
    }
  }
  if (coherence) {
    const FrequencyResponse& c = *coherence;
    if (c.num_outputs() != p || c.num_inputs() != m || c.num_frequencies() != F ||
        !(c.grid().omega().array() == response.grid().omega().array()).all()) {
      throw std::invalid_argument(fmt::format(
          "FrfMatrix: the coherence is {}×{} at {} frequencies; it must be the response's {}×{} "
          "on the response's grid.",
          c.num_outputs(), c.num_inputs(), c.num_frequencies(), p, m));
    }
    for (int k = 0; k < F; ++k)
      for (int j = 0; j < m; ++j)
        for (int i = 0; i < p; ++i) {
          const double g = c(k, i, j).real();
          if (!(g >= 0.0 && g <= 1.0)) {
            throw std::invalid_argument(fmt::format(
                "FrfMatrix: the coherence of entry ({}, {}) at {} Hz is {}; coherence lies in "
                "[0, 1].",
                i + 1, j + 1, f(k), g));
          }
        }
  }
}

namespace {

// Indices of `names` among `channels`, or every index when `names` is empty.
std::vector<int> Indices(const std::vector<ChannelInfo>& channels,
                         const std::vector<std::string>& names, const char* side) {
  std::vector<int> idx;
  if (names.empty()) {
    for (size_t k = 0; k < channels.size(); ++k) idx.push_back(static_cast<int>(k));
    return idx;
  }
  for (const std::string& name : names) {
    int found = -1;
    for (size_t k = 0; k < channels.size(); ++k) {
      if (channels[k].name == name) found = static_cast<int>(k);
    }
    if (found < 0) {
      std::string list;
      for (const ChannelInfo& c : channels) list += (list.empty() ? "" : ", ") + c.name;
      throw std::invalid_argument(
          fmt::format("no {} named '{}'; the {}s are: {}.", side, name, side, list));
    }
    for (int k : idx) {
      if (k == found)
        throw std::invalid_argument(fmt::format("{} '{}' is named twice.", side, name));
    }
    idx.push_back(found);
  }
  return idx;
}

}  // namespace

FrfMatrix SelectChannels(const FrfMatrix& m, const std::vector<std::string>& outputs,
                         const std::vector<std::string>& inputs) {
  const std::vector<int> o = Indices(m.outputs, outputs, "output");
  const std::vector<int> i = Indices(m.inputs, inputs, "input");
  FrfMatrix s;
  s.function = m.function;
  std::vector<std::string> out_names, in_names;
  for (int k : o) {
    s.outputs.push_back(m.outputs[k]);
    out_names.push_back(m.outputs[k].name);
  }
  for (int k : i) {
    s.inputs.push_back(m.inputs[k]);
    in_names.push_back(m.inputs[k].name);
  }
  const int F = m.response.num_frequencies();
  s.response = FrequencyResponse(m.response.grid(), static_cast<int>(o.size()),
                                 static_cast<int>(i.size()), in_names, out_names);
  for (int f = 0; f < F; ++f)
    for (size_t a = 0; a < o.size(); ++a)
      for (size_t b = 0; b < i.size(); ++b)
        s.response(f, static_cast<int>(a), static_cast<int>(b)) = m.response(f, o[a], i[b]);
  if (m.coherence) {
    s.coherence = FrequencyResponse(m.response.grid(), static_cast<int>(o.size()),
                                    static_cast<int>(i.size()), in_names, out_names);
    for (int f = 0; f < F; ++f)
      for (size_t a = 0; a < o.size(); ++a)
        for (size_t b = 0; b < i.size(); ++b)
          (*s.coherence)(f, static_cast<int>(a), static_cast<int>(b)) =
              (*m.coherence)(f, o[a], i[b]);
  }
  return s;
}

}  // namespace metabeam::lti
