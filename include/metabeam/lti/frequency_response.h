#pragma once
/// @file
/// Frequency-response data: a complex cube over a frequency grid.

#include <Eigen/Dense>
#include <complex>
#include <string>
#include <vector>

#include "metabeam/lti/frequency_grid.h"

namespace metabeam::lti {

/// A complex frequency response H(jω_k), k = 0…F−1, each a p×m matrix (outputs × inputs).
///
/// Storage is one contiguous column-major p×m block per frequency, so `Matrix(k)` is a
/// zero-copy Eigen map and `Channel(i, j)` gathers one entry over the grid.
class FrequencyResponse {
 public:
  using Complex = std::complex<double>;
  using MatrixMap = Eigen::Map<Eigen::MatrixXcd>;
  using ConstMatrixMap = Eigen::Map<const Eigen::MatrixXcd>;

  FrequencyResponse() = default;
  /// A zero response of the given shape. Empty name lists get the defaults `u1…`, `y1…`.
  /// @throws std::invalid_argument if p or m is negative or a name list has the wrong length.
  FrequencyResponse(FrequencyGrid grid, int num_outputs, int num_inputs,
                    std::vector<std::string> input_names = {},
                    std::vector<std::string> output_names = {});

  const FrequencyGrid& grid() const { return grid_; }
  int num_frequencies() const { return grid_.size(); }
  int num_outputs() const { return p_; }
  int num_inputs() const { return m_; }
  const std::vector<std::string>& input_names() const { return input_names_; }
  const std::vector<std::string>& output_names() const { return output_names_; }

  /// H(jω_k) as a p×m matrix view.
  MatrixMap Matrix(int k) { return MatrixMap(data_.data() + Offset(k), p_, m_); }
  ConstMatrixMap Matrix(int k) const { return ConstMatrixMap(data_.data() + Offset(k), p_, m_); }
  /// Entry (output i, input j) at frequency k.
  Complex& operator()(int k, int i, int j) {
    return data_[Offset(k) + i + static_cast<size_t>(j) * p_];
  }
  Complex operator()(int k, int i, int j) const {
    return data_[Offset(k) + i + static_cast<size_t>(j) * p_];
  }

  /// Entry (output i, input j) over the whole grid (length F).
  /// @throws std::invalid_argument if i or j is out of range.
  Eigen::VectorXcd Channel(int i, int j) const;
  /// Channel by names. @throws std::invalid_argument if a name is unknown.
  Eigen::VectorXcd Channel(const std::string& output, const std::string& input) const;
  /// |H_ij(jω)| over the grid.
  Eigen::VectorXd Magnitude(int i, int j) const;
  /// 20 log10 |H_ij(jω)| over the grid (dB).
  Eigen::VectorXd MagnitudeDb(int i, int j) const;
  /// arg H_ij(jω) over the grid in rad; unwrapped along the grid when `unwrap` is true.
  Eigen::VectorXd PhaseRad(int i, int j, bool unwrap = false) const;

  /// The sub-response with the given outputs and inputs (indices, in that order).
  /// @throws std::invalid_argument on an index out of range.
  FrequencyResponse Select(const std::vector<int>& outputs, const std::vector<int>& inputs) const;

  /// Raw storage, F blocks of p×m column-major complex values.
  const std::vector<Complex>& data() const { return data_; }

 private:
  size_t Offset(int k) const { return static_cast<size_t>(k) * p_ * m_; }
  void CheckChannel(int i, int j) const;

  FrequencyGrid grid_;
  int p_ = 0, m_ = 0;
  std::vector<std::string> input_names_, output_names_;
  std::vector<Complex> data_;
};

}  // namespace metabeam::lti
