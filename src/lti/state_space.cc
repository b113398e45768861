#include "metabeam/lti/state_space.h"

#include <fmt/format.h>

#include <set>

#include "internal/lu.h"
#include "metabeam/lti/balance.h"
#include "metabeam/lti/eigenvalues.h"

namespace metabeam::lti {
namespace {

void CheckFinite(const Eigen::MatrixXd& M, const char* name) {
  for (Eigen::Index j = 0; j < M.cols(); ++j) {
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
      if (!std::isfinite(M(i, j))) {
        throw std::invalid_argument(
            fmt::format("StateSpace(): {}({}, {}) must be finite; got {}.", name, i, j, M(i, j)));
      }
    }
  }
}

void CheckNames(std::vector<std::string>& names, int count, const char* what,
                const std::string& prefix) {
  if (names.empty()) {
    names = DefaultNames(prefix, count);
    return;
  }
  if (static_cast<int>(names.size()) != count) {
    throw std::invalid_argument(
        fmt::format("StateSpace(): {} must have {} names; got {}.", what, count, names.size()));
  }
  std::set<std::string> seen;
  for (const auto& name : names) {
    if (!seen.insert(name).second) {
      throw std::invalid_argument(
          fmt::format("StateSpace(): {} must be unique; '{}' repeats.", what, name));
    }
  }
}

}  // namespace

std::vector<std::string> DefaultNames(const std::string& prefix, int count) {
  std::vector<std::string> names;
  names.reserve(count);
  for (int i = 1; i <= count; ++i) names.push_back(prefix + std::to_string(i));
  return names;
}

StateSpace::StateSpace(Eigen::MatrixXd A, Eigen::MatrixXd B, Eigen::MatrixXd C, Eigen::MatrixXd D,
                       std::vector<std::string> input_names, std::vector<std::string> output_names)
    : A_(std::move(A)),
      B_(std::move(B)),
      C_(std::move(C)),
      D_(std::move(D)),
      input_names_(std::move(input_names)),
      output_names_(std::move(output_names)) {
  const auto n = A_.rows();
  if (A_.cols() != n) {
    throw std::invalid_argument(
        fmt::format("StateSpace(): A must be square; got {}×{}.", A_.rows(), A_.cols()));
  }
  // With no states, B and C may come as 0×m and p×0; take the sizes from D then.
  if (B_.rows() != n) {
    throw std::invalid_argument(
        fmt::format("StateSpace(): B must have {} rows (the size of A); got {}.", n, B_.rows()));
  }
  if (C_.cols() != n) {
    throw std::invalid_argument(
        fmt::format("StateSpace(): C must have {} columns (the size of A); got {}.", n, C_.cols()));
  }
  if (D_.rows() != C_.rows() || D_.cols() != B_.cols()) {
    throw std::invalid_argument(
        fmt::format("StateSpace(): D must be {}×{} (outputs of C × inputs of B); got {}×{}.",
                    C_.rows(), B_.cols(), D_.rows(), D_.cols()));
  }
  CheckFinite(A_, "A");
  CheckFinite(B_, "B");
  CheckFinite(C_, "C");
  CheckFinite(D_, "D");
  CheckNames(input_names_, num_inputs(), "input names", "u");
  CheckNames(output_names_, num_outputs(), "output names", "y");
}

int StateSpace::InputIndex(const std::string& name) const {
  for (int i = 0; i < num_inputs(); ++i)
    if (input_names_[i] == name) return i;
  throw std::invalid_argument(fmt::format("StateSpace::InputIndex(): no input named '{}'.", name));
}

int StateSpace::OutputIndex(const std::string& name) const {
  for (int i = 0; i < num_outputs(); ++i)
    if (output_names_[i] == name) return i;
  throw std::invalid_argument(
      fmt::format("StateSpace::OutputIndex(): no output named '{}'.", name));
}

StateSpace StateSpace::Select(const std::vector<int>& outputs,
                              const std::vector<int>& inputs) const {
  Eigen::MatrixXd B(num_states(), inputs.size()), C(outputs.size(), num_states()),
      D(outputs.size(), inputs.size());
  std::vector<std::string> in_names, out_names;
  for (size_t j = 0; j < inputs.size(); ++j) {
    if (inputs[j] < 0 || inputs[j] >= num_inputs()) {
      throw std::invalid_argument(
          fmt::format("StateSpace::Select(): input index must be in [0, {}); got {}.", num_inputs(),
                      inputs[j]));
    }
    B.col(j) = B_.col(inputs[j]);
    in_names.push_back(input_names_[inputs[j]]);
  }
  for (size_t i = 0; i < outputs.size(); ++i) {
    if (outputs[i] < 0 || outputs[i] >= num_outputs()) {
      throw std::invalid_argument(
          fmt::format("StateSpace::Select(): output index must be in [0, {}); got {}.",
                      num_outputs(), outputs[i]));
    }
    C.row(i) = C_.row(outputs[i]);
    out_names.push_back(output_names_[outputs[i]]);
    for (size_t j = 0; j < inputs.size(); ++j) D(i, j) = D_(outputs[i], inputs[j]);
  }
  return StateSpace(A_, std::move(B), std::move(C), std::move(D), std::move(in_names),
                    std::move(out_names));
}

StateSpace StateSpace::Transformed(const Eigen::MatrixXd& T) const {
  if (T.rows() != num_states() || T.cols() != num_states()) {
    throw std::invalid_argument(
        fmt::format("StateSpace::Transformed(): T must be {}×{}; got {}×{}.", num_states(),
                    num_states(), T.rows(), T.cols()));
  }
  Eigen::PartialPivLU<Eigen::MatrixXd> lu(T);
  // Beyond this condition the transformed model would carry more rounding than information.
  constexpr double kMinRcond = 1e-14;
  if (internal::HasUnusablePivot(lu) || lu.rcond() < kMinRcond) {
    throw std::invalid_argument(fmt::format(
        "StateSpace::Transformed(): T must be invertible; its reciprocal condition is {:.3g}.",
        lu.rcond()));
  }
  return StateSpace(lu.solve(A_ * T), lu.solve(B_), C_ * T, D_, input_names_, output_names_);
}

Eigen::MatrixXcd StateSpace::Evaluate(std::complex<double> s) const {
  if (num_states() == 0) return D_.cast<std::complex<double>>();
  Eigen::MatrixXcd M = -A_.cast<std::complex<double>>();
  M.diagonal().array() += s;
  const Eigen::PartialPivLU<Eigen::MatrixXcd> lu(M);
  if (internal::HasUnusablePivot(lu)) {
    throw std::runtime_error(fmt::format(
        "StateSpace::Evaluate(): sI − A is singular at s = {}{:+}j (a pole).", s.real(), s.imag()));
  }
  return C_.cast<std::complex<double>>() * lu.solve(B_.cast<std::complex<double>>()) +
         D_.cast<std::complex<double>>();
}

Eigen::VectorXcd StateSpace::Poles() const {
  if (num_states() == 0) return {};
  const Balanced balanced = Balance(A_);
  return Eigenvalues(balanced.A, "StateSpace::Poles()");
}

}  // namespace metabeam::lti
