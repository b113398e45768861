#pragma once
/// @file
/// Continuous-time linear time-invariant model in state-space form.

#include <Eigen/Dense>
#include <string>
#include <vector>

namespace metabeam::lti {

/// A continuous-time state-space model
///
///     ẋ = A x + B u,   y = C x + D u,     G(s) = C (sI − A)⁻¹ B + D.
///
/// | matrix | shape | meaning                         |
/// |--------|-------|---------------------------------|
/// | A      | n×n   | state matrix (1/s)              |
/// | B      | n×m   | input matrix                    |
/// | C      | p×n   | output matrix                   |
/// | D      | p×m   | feedthrough                     |
///
/// Each input and output carries a name (default `u1..um`, `y1..yp`). Units are whatever the
/// channels carry (SI; metabeam's plants map volts to volts, see docs/theory.md §1).
/// A model with n = 0 states is a static gain D.
class StateSpace {
 public:
  /// Builds and validates the model. Empty name lists get the default names.
  /// @throws std::invalid_argument if shapes disagree, an entry is not finite, or a name list
  ///         has the wrong length or a duplicate.
  StateSpace(Eigen::MatrixXd A, Eigen::MatrixXd B, Eigen::MatrixXd C, Eigen::MatrixXd D,
             std::vector<std::string> input_names = {}, std::vector<std::string> output_names = {});

  const Eigen::MatrixXd& A() const { return A_; }
  const Eigen::MatrixXd& B() const { return B_; }
  const Eigen::MatrixXd& C() const { return C_; }
  const Eigen::MatrixXd& D() const { return D_; }
  const std::vector<std::string>& input_names() const { return input_names_; }
  const std::vector<std::string>& output_names() const { return output_names_; }

  /// Number of states n.
  int num_states() const { return static_cast<int>(A_.rows()); }
  /// Number of inputs m.
  int num_inputs() const { return static_cast<int>(B_.cols()); }
  /// Number of outputs p.
  int num_outputs() const { return static_cast<int>(C_.rows()); }

  /// Index of the input called `name`. @throws std::invalid_argument if there is none.
  int InputIndex(const std::string& name) const;
  /// Index of the output called `name`. @throws std::invalid_argument if there is none.
  int OutputIndex(const std::string& name) const;

  /// The sub-model from the inputs `inputs` to the outputs `outputs` (indices, in that order).
  /// @throws std::invalid_argument on an index out of range.
  StateSpace Select(const std::vector<int>& outputs, const std::vector<int>& inputs) const;

  /// The similar model (T⁻¹ A T, T⁻¹ B, C T, D) for the state change x = T z; G(s) is unchanged.
  /// @throws std::invalid_argument if T is not n×n or is numerically singular.
  StateSpace Transformed(const Eigen::MatrixXd& T) const;

  /// G(s) at one complex frequency by a dense LU solve of (sI − A) X = B. This is the plain
  /// reference evaluation; EvaluateFrequencyResponse (frequency_evaluation.h) is the fast one.
  Eigen::MatrixXcd Evaluate(std::complex<double> s) const;

  /// Eigenvalues of A (the open-loop poles), unsorted.
  Eigen::VectorXcd Poles() const;

 private:
  Eigen::MatrixXd A_, B_, C_, D_;
  std::vector<std::string> input_names_, output_names_;
};

/// Default channel names: `prefix1`, `prefix2`, … `prefix{count}`.
std::vector<std::string> DefaultNames(const std::string& prefix, int count);

}  // namespace metabeam::lti
