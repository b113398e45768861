#pragma once
// Singularity test for LU factorizations used inside per-frequency loops.

#include <Eigen/Dense>
#include <cmath>

namespace metabeam::internal {

// True when the factorization has an exactly zero or non-finite pivot, i.e. the solve would
// divide by zero or propagate NaN. A determinant test would underflow for large well-conditioned
// matrices; a condition estimate would cost O(n²) more per frequency.
template <typename LU>
bool HasUnusablePivot(const LU& lu) {
  const auto d = lu.matrixLU().diagonal();
  for (Eigen::Index i = 0; i < d.size(); ++i) {
    const double a = std::abs(d[i]);
    if (!(a > 0.0) || !std::isfinite(a)) return true;
  }
  return false;
}

}  // namespace metabeam::internal
