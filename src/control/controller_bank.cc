#include "metabeam/control/controller_bank.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace metabeam::control {
namespace {

bool Same(const ResonantLowPass& a, const ResonantLowPass& b) {
  return a.sign == b.sign && a.gain == b.gain && a.zeta == b.zeta && a.omega_c == b.omega_c;
}

}  // namespace

ControllerBank ControllerBank::Identical(int n, const ResonantLowPass& law) {
  if (n < 1) {
    throw std::invalid_argument(
        fmt::format("ControllerBank::Identical(): the number of cells must be >= 1; got {}.", n));
  }
  law.Validate();
  return ControllerBank(std::vector<ResonantLowPass>(n, law));
}

ControllerBank ControllerBank::PerCell(std::vector<ResonantLowPass> laws) {
  if (laws.empty()) {
    throw std::invalid_argument("ControllerBank::PerCell(): at least one controller is needed.");
  }
  for (size_t i = 0; i < laws.size(); ++i) {
    try {
      laws[i].Validate();
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format("ControllerBank: cell {}: {}", i + 1, e.what()));
    }
  }
  return ControllerBank(std::move(laws));
}

bool ControllerBank::IsIdentical() const { return IsIdenticalFrom(0); }

bool ControllerBank::IsIdenticalFrom(int first) const {
  for (int i = first + 1; i < size(); ++i)
    if (!Same(laws_[i], laws_[first])) return false;
  return true;
}

std::vector<double> ControllerBank::GainDirection(double* largest) const {
  std::vector<double> d(laws_.size());
  double top = 0.0;
  for (size_t i = 0; i < laws_.size(); ++i) {
    d[i] = laws_[i].DcGain();
    top = std::max(top, std::abs(d[i]));
  }
  if (top > 0.0)
    for (double& x : d) x /= top;
  *largest = top;
  return d;
}

bool SameGainDirection(const std::vector<double>& a, const std::vector<double>& b) {
  constexpr double kTolerance = 4.0 * std::numeric_limits<double>::epsilon();
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (!(std::abs(a[i] - b[i]) <= kTolerance * std::max(std::abs(a[i]), std::abs(b[i]))))
      return false;
  return true;
}

bool ControllerBank::HasCommonLaw() const {
  for (const ResonantLowPass& law : laws_)
    if (law.zeta != laws_[0].zeta || law.omega_c != laws_[0].omega_c) return false;
  return true;
}

Eigen::MatrixXcd ControllerBank::Evaluate(const lti::FrequencyGrid& grid) const {
  Eigen::MatrixXcd c;
  Evaluate(grid, &c);
  return c;
}

void ControllerBank::Evaluate(const lti::FrequencyGrid& grid, Eigen::MatrixXcd* out) const {
  Eigen::MatrixXcd& c = *out;
  if (c.rows() != grid.size() || c.cols() != size()) c.resize(grid.size(), size());
  for (int i = 0; i < size(); ++i) {
    if (i > 0 && Same(laws_[i], laws_[i - 1])) {
      c.col(i) = c.col(i - 1);
      continue;
    }
    for (int k = 0; k < grid.size(); ++k) c(k, i) = laws_[i].EvaluateAt(grid[k]);
  }
}

lti::FrequencyResponse ControllerBank::FrequencyResponse(const lti::FrequencyGrid& grid) const {
  const Eigen::MatrixXcd c = Evaluate(grid);
  lti::FrequencyResponse out(grid, size(), size());
  for (int k = 0; k < grid.size(); ++k)
    for (int i = 0; i < size(); ++i) out(k, i, i) = c(k, i);
  return out;
}

lti::StateSpace ControllerBank::ToStateSpace() const {
  const int n = size();
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * n, 2 * n), B = Eigen::MatrixXd::Zero(2 * n, n),
                  C = Eigen::MatrixXd::Zero(n, 2 * n), D = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i) {
    const lti::StateSpace ci = laws_[i].ToStateSpace();
    A.block<2, 2>(2 * i, 2 * i) = ci.A();
    B.block<2, 1>(2 * i, i) = ci.B();
    C.block<1, 2>(i, 2 * i) = ci.C();
  }
  return lti::StateSpace(A, B, C, D, lti::DefaultNames("y", n), lti::DefaultNames("c", n));
}

ControllerBank ControllerBank::WithGainScaled(double scale) const {
  std::vector<ResonantLowPass> laws = laws_;
  for (auto& law : laws) law = law.WithGainScaled(scale);
  return ControllerBank(std::move(laws));
}

}  // namespace metabeam::control
