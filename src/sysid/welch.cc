#include "metabeam/sysid/welch.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <memory>
#include <mutex>
#include <numbers>
#include <stdexcept>
#include <type_traits>

#include "internal/fftw.h"
#include "metabeam/digital/excitation.h"

namespace metabeam::sysid {
namespace {

using metabeam::internal::FftwArray;
using metabeam::internal::Plan;

void CheckFinite(std::span<const double> x, const std::string& name) {
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (!std::isfinite(x[k])) {
      throw std::invalid_argument(
          fmt::format("EstimateH1(): {}[{}] is not finite; got {}.", name, k, x[k]));
    }
  }
}

}  // namespace

const char* ToString(Window window) {
  switch (window) {
    case Window::kHann:
      return "hann";
    case Window::kRectangular:
      return "rectangular";
  }
  return "?";
}

Window WindowFromString(const std::string& name) {
  for (Window w : {Window::kHann, Window::kRectangular}) {
    if (name == ToString(w)) return w;
  }
  throw std::invalid_argument(
      fmt::format("a window must be \"hann\" or \"rectangular\"; got \"{}\".", name));
}

void WelchOptions::Validate() const {
  if (segment_length < 8) {
    throw std::invalid_argument(fmt::format(
        "WelchOptions::Validate(): segment_length must be >= 8; got {}.", segment_length));
  }
  if (!(overlap >= 0.0) || !(overlap < 1.0)) {
    throw std::invalid_argument(
        fmt::format("WelchOptions::Validate(): overlap must lie in [0, 1); got {}.", overlap));
  }
  const double shared = std::round(overlap * segment_length);
  if (!(segment_length - shared >= 1.0)) {
    throw std::invalid_argument(fmt::format(
        "WelchOptions::Validate(): overlap {} of segment_length {} leaves a hop of 0 samples; "
        "use a smaller overlap.",
        overlap, segment_length));
  }
}

int WelchOptions::hop() const {
  Validate();
  return segment_length - static_cast<int>(std::lround(overlap * segment_length));
}

FrfEstimate EstimateH1(std::span<const double> reference,
                       std::span<const std::span<const double>> outputs, double fs_hz,
                       const WelchOptions& options) {
  options.Validate();
  if (!(fs_hz > 0.0) || !std::isfinite(fs_hz))
    throw std::invalid_argument(fmt::format("EstimateH1(): fs_hz must be > 0; got {}.", fs_hz));
  const std::size_t L = static_cast<std::size_t>(options.segment_length);
  const std::size_t N = reference.size();
  if (N < L) {
    throw std::invalid_argument(
        fmt::format("EstimateH1(): the reference has {} samples, fewer than one segment "
                    "(options.segment_length = {}).",
                    N, L));
  }
  for (std::size_t j = 0; j < outputs.size(); ++j) {
    if (outputs[j].size() != N) {
      throw std::invalid_argument(
          fmt::format("EstimateH1(): outputs[{}] has {} samples; the reference has {}.", j,
                      outputs[j].size(), N));
    }
  }
  CheckFinite(reference, "reference");
  for (std::size_t j = 0; j < outputs.size(); ++j)
    CheckFinite(outputs[j], fmt::format("outputs[{}]", j));

  const std::size_t hop = static_cast<std::size_t>(options.hop());
  const std::size_t segments = 1 + (N - L) / hop;
  const Eigen::Index bins = static_cast<Eigen::Index>(L / 2 + 1);
  const Eigen::Index ny = static_cast<Eigen::Index>(outputs.size());

  std::vector<double> window(L, 1.0);
  if (options.window == Window::kHann) {
    for (std::size_t n = 0; n < L; ++n) {
      window[n] = 0.5 * (1.0 - std::cos(2.0 * std::numbers::pi * static_cast<double>(n) /
                                        static_cast<double>(L)));
    }
  }
  double window_power = 0.0;
  for (double w : window) window_power += w * w;

  auto in = FftwArray<double>(L);
  auto out = FftwArray<fftw_complex>(static_cast<std::size_t>(bins));
  Plan plan;
  {
    std::lock_guard<std::mutex> lock(metabeam::internal::FftwPlannerLock());
    plan.reset(fftw_plan_dft_r2c_1d(options.segment_length, in.get(), out.get(), FFTW_ESTIMATE));
  }
  if (!plan) throw std::runtime_error("EstimateH1(): FFTW could not plan the segment transform.");
  // fftw_complex is layout-compatible with std::complex<double> (FFTW manual §4.1.1).
  const std::complex<double>* X = reinterpret_cast<const std::complex<double>*>(out.get());

  // Raw sums over segments; scaled once at the end.
  Eigen::VectorXcd D(bins);
  Eigen::VectorXd sdd = Eigen::VectorXd::Zero(bins);
  Eigen::MatrixXcd sdy = Eigen::MatrixXcd::Zero(bins, ny);
  Eigen::MatrixXd syy = Eigen::MatrixXd::Zero(bins, ny);
  auto transform = [&](std::span<const double> x, std::size_t start) {
    const double* s = x.data() + start;
    for (std::size_t n = 0; n < L; ++n) in[n] = window[n] * s[n];
    fftw_execute(plan.get());
  };
  for (std::size_t m = 0; m < segments; ++m) {
    const std::size_t start = m * hop;
    transform(reference, start);
    for (Eigen::Index k = 0; k < bins; ++k) {
      D(k) = X[k];
      sdd(k) += std::norm(X[k]);
    }
    for (Eigen::Index j = 0; j < ny; ++j) {
      transform(outputs[static_cast<std::size_t>(j)], start);
      std::complex<double>* cross = sdy.col(j).data();
      double* power = syy.col(j).data();
      for (Eigen::Index k = 0; k < bins; ++k) {
        cross[k] += std::conj(D(k)) * X[k];
        power[k] += std::norm(X[k]);
      }
    }
  }

  FrfEstimate e;
  e.segments = static_cast<int>(segments);
  e.f_hz.resize(bins);
  e.reference_psd.resize(bins);
  e.H.resize(bins, ny);
  e.coherence.resize(bins, ny);
  e.output_psd.resize(bins, ny);
  const double base = 1.0 / (static_cast<double>(segments) * fs_hz * window_power);
  for (Eigen::Index k = 0; k < bins; ++k) {
    const bool edge = k == 0 || (L % 2 == 0 && k == bins - 1);
    const double scale = (edge ? 1.0 : 2.0) * base;
    e.f_hz(k) = static_cast<double>(k) * fs_hz / static_cast<double>(L);
    e.reference_psd(k) = scale * sdd(k);
    for (Eigen::Index j = 0; j < ny; ++j) {
      e.output_psd(k, j) = scale * syy(k, j);
      // The ratios use the raw sums: the scale cancels.
      e.H(k, j) = sdd(k) > 0.0 ? sdy(k, j) / sdd(k) : std::complex<double>(0.0, 0.0);
      const double denominator = sdd(k) * syy(k, j);
      // Cauchy–Schwarz bounds γ² by 1; rounding may not.
      e.coherence(k, j) =
          denominator > 0.0 ? std::min(1.0, std::norm(sdy(k, j)) / denominator) : 0.0;
    }
  }
  return e;
}

FrfEstimate EstimateH1(std::span<const double> reference,
                       const std::vector<const std::vector<double>*>& outputs, double fs_hz,
                       const WelchOptions& options) {
  std::vector<std::span<const double>> views;
  views.reserve(outputs.size());
  for (std::size_t j = 0; j < outputs.size(); ++j) {
    if (outputs[j] == nullptr)
      throw std::invalid_argument(fmt::format("EstimateH1(): outputs[{}] is null.", j));
    views.emplace_back(*outputs[j]);
  }
  return EstimateH1(reference, std::span<const std::span<const double>>(views), fs_hz, options);
}

TransmissibilityEstimate EstimateTransmissibility(const FrfEstimate& e, int output,
                                                  int reference_output) {
  const int columns = static_cast<int>(e.H.cols());
  if (output < 0 || output >= columns) {
    throw std::invalid_argument(fmt::format(
        "EstimateTransmissibility(): output must lie in [0, {}); got {}.", columns, output));
  }
  if (reference_output < 0 || reference_output >= columns) {
    throw std::invalid_argument(
        fmt::format("EstimateTransmissibility(): reference_output must lie in [0, {}); got {}.",
                    columns, reference_output));
  }
  if (e.coherence.rows() != e.H.rows() || e.coherence.cols() != e.H.cols() ||
      e.f_hz.size() != e.H.rows()) {
    throw std::invalid_argument(fmt::format(
        "EstimateTransmissibility(): the estimate's f_hz ({}), H ({} × {}) and coherence ({} × "
        "{}) disagree in shape.",
        e.f_hz.size(), e.H.rows(), e.H.cols(), e.coherence.rows(), e.coherence.cols()));
  }
  TransmissibilityEstimate t;
  t.f_hz = e.f_hz;
  const Eigen::Index bins = e.H.rows();
  t.T.resize(bins);
  t.coherence.resize(bins);
  for (Eigen::Index k = 0; k < bins; ++k) {
    const std::complex<double> h_ref = e.H(k, reference_output);
    const bool defined = h_ref != std::complex<double>(0.0, 0.0);
    t.T(k) = defined ? e.H(k, output) / h_ref : std::complex<double>(0.0, 0.0);
    t.coherence(k) =
        defined ? std::min(e.coherence(k, output), e.coherence(k, reference_output)) : 0.0;
  }
  return t;
}

}  // namespace metabeam::sysid
