#pragma once
/// @file
/// Fast and accurate evaluation of G(jω) on a frequency grid.

#include "metabeam/lti/frequency_grid.h"
#include "metabeam/lti/frequency_response.h"
#include "metabeam/lti/modal_state_space.h"
#include "metabeam/lti/state_space.h"

namespace metabeam::lti {

/// How a general state-space model is evaluated on a grid.
enum class EvaluationMethod {
  /// Balance A, reduce to upper Hessenberg form H = Qᵀ A Q once, then per frequency solve
  /// (jω I − H) X = Qᵀ B with an O(n²) Hessenberg elimination (adjacent-row pivoting).
  /// Backward stable for any A, including defective ones. The default.
  kHessenberg,
  /// Balance A, diagonalize A = V Λ V⁻¹ once, then G = C V diag(1/(jω − λ)) V⁻¹ B + D per
  /// frequency (O(n·p·m)). Falls back to kHessenberg when the eigenvector matrix is
  /// ill-conditioned (cond(V) > 1e6, A defective or nearly so).
  kEigen,
  /// A dense LU solve of (jω I − A) X = B per frequency (O(n³)): the plain reference.
  kDirect,
};

/// Spells an EvaluationMethod: "hessenberg", "eigen", "direct".
const char* ToString(EvaluationMethod method);
/// Parses the spelling of ToString. @throws std::invalid_argument on an unknown name.
EvaluationMethod EvaluationMethodFromString(const std::string& name);

/// G(jω_k) = C (jω_k I − A)⁻¹ B + D for every grid point (F×p×m), channel names carried over.
/// Accuracy (kHessenberg): error ≤ 1e-9 relative to the largest entry at each frequency on
/// lightly damped (ζ = 0.1 %) models whose modes spread over three decades (tested on 200
/// states). @throws std::runtime_error if jω_k I − A is exactly singular (a pole on the grid).
FrequencyResponse EvaluateFrequencyResponse(
    const StateSpace& ss, const FrequencyGrid& grid,
    EvaluationMethod method = EvaluationMethod::kHessenberg);

/// G(jω_k) of a modal model by the modal sum Σ_r (c_r + jω v_r) b_rᵀ h_r(ω) + D with
/// h_r = 1/(ω_r² − ω² + 2jζ_rω_rω); O(N·p·m) per frequency and exact to round-off.
/// @throws std::runtime_error if an undamped mode lies exactly on a grid point.
FrequencyResponse EvaluateFrequencyResponse(const ModalStateSpace& modal,
                                            const FrequencyGrid& grid);

}  // namespace metabeam::lti
