#include "metabeam/lti/frequency_response.h"

#include <fmt/format.h>

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "metabeam/lti/state_space.h"

namespace metabeam::lti {

FrequencyResponse::FrequencyResponse(FrequencyGrid grid, int num_outputs, int num_inputs,
                                     std::vector<std::string> input_names,
                                     std::vector<std::string> output_names)
    : grid_(std::move(grid)),
      p_(num_outputs),
      m_(num_inputs),
      input_names_(std::move(input_names)),
      output_names_(std::move(output_names)) {
  if (p_ < 0 || m_ < 0) {
    throw std::invalid_argument(
        fmt::format("FrequencyResponse(): sizes must be >= 0; got {} outputs, {} inputs.", p_, m_));
  }
  if (input_names_.empty()) input_names_ = DefaultNames("u", m_);
  if (output_names_.empty()) output_names_ = DefaultNames("y", p_);
  if (static_cast<int>(input_names_.size()) != m_ || static_cast<int>(output_names_.size()) != p_) {
    throw std::invalid_argument(
        fmt::format("FrequencyResponse(): expected {} input and {} output names; got {} and {}.",
                    m_, p_, input_names_.size(), output_names_.size()));
  }
  data_.assign(static_cast<size_t>(grid_.size()) * p_ * m_, Complex(0.0, 0.0));
}

void FrequencyResponse::CheckChannel(int i, int j) const {
  if (i < 0 || i >= p_ || j < 0 || j >= m_) {
    throw std::invalid_argument(fmt::format(
        "FrequencyResponse: channel ({}, {}) is outside the {}×{} response.", i, j, p_, m_));
  }
}

Eigen::VectorXcd FrequencyResponse::Channel(int i, int j) const {
  CheckChannel(i, j);
  Eigen::VectorXcd h(num_frequencies());
  for (int k = 0; k < num_frequencies(); ++k) h[k] = (*this)(k, i, j);
  return h;
}

Eigen::VectorXcd FrequencyResponse::Channel(const std::string& output,
                                            const std::string& input) const {
  auto find = [](const std::vector<std::string>& names, const std::string& name, const char* what) {
    for (size_t k = 0; k < names.size(); ++k)
      if (names[k] == name) return static_cast<int>(k);
    throw std::invalid_argument(
        fmt::format("FrequencyResponse::Channel(): no {} named '{}'.", what, name));
  };
  return Channel(find(output_names_, output, "output"), find(input_names_, input, "input"));
}

Eigen::VectorXd FrequencyResponse::Magnitude(int i, int j) const {
  return Channel(i, j).cwiseAbs();
}

Eigen::VectorXd FrequencyResponse::MagnitudeDb(int i, int j) const {
  return 20.0 * Magnitude(i, j).array().log10();
}

Eigen::VectorXd FrequencyResponse::PhaseRad(int i, int j, bool unwrap) const {
  const Eigen::VectorXcd h = Channel(i, j);
  Eigen::VectorXd phase(h.size());
  for (Eigen::Index k = 0; k < h.size(); ++k) phase[k] = std::arg(h[k]);
  if (unwrap) {
    // Add the multiple of 2π that keeps each step between neighbours within (−π, π].
    constexpr double kPi = std::numbers::pi;
    double offset = 0.0;
    for (Eigen::Index k = 1; k < h.size(); ++k) {
      const double step = std::arg(h[k]) - std::arg(h[k - 1]);
      if (step > kPi) offset -= 2.0 * kPi;
      if (step < -kPi) offset += 2.0 * kPi;
      phase[k] += offset;
    }
  }
  return phase;
}

FrequencyResponse FrequencyResponse::Select(const std::vector<int>& outputs,
                                            const std::vector<int>& inputs) const {
  std::vector<std::string> in_names, out_names;
  for (int j : inputs) {
    if (j < 0 || j >= m_) {
      throw std::invalid_argument(fmt::format(
          "FrequencyResponse::Select(): input index must be in [0, {}); got {}.", m_, j));
    }
    in_names.push_back(input_names_[j]);
  }
  for (int i : outputs) {
    if (i < 0 || i >= p_) {
      throw std::invalid_argument(fmt::format(
          "FrequencyResponse::Select(): output index must be in [0, {}); got {}.", p_, i));
    }
    out_names.push_back(output_names_[i]);
  }
  FrequencyResponse out(grid_, static_cast<int>(outputs.size()), static_cast<int>(inputs.size()),
                        std::move(in_names), std::move(out_names));
  for (int k = 0; k < num_frequencies(); ++k)
    for (size_t j = 0; j < inputs.size(); ++j)
      for (size_t i = 0; i < outputs.size(); ++i)
        out(k, static_cast<int>(i), static_cast<int>(j)) = (*this)(k, outputs[i], inputs[j]);
  return out;
}

}  // namespace metabeam::lti
