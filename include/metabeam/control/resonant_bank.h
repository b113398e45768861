#pragma once
/// @file
/// A resonant controller bank specified relative to the plant, as project files give it.

#include <optional>
#include <vector>

#include "metabeam/control/controller_bank.h"
#include "metabeam/control/loop_plant.h"

namespace metabeam::control {

/// Identical-law resonant controllers whose gains are set from the plant's quasi-static gains.
///
// clang-format off
/// | field         | meaning                                         | default (source)       |
/// |---------------|-------------------------------------------------|------------------------|
/// | fc_hz         | targeted frequency f_c, Hz                      | 500 (docs/theory.md §10, A) |
/// | zeta          | controller damping ζ                            | 0.1 (docs/theory.md §10, A) |
/// | gain_fraction | g_i = gain_fraction / abs(G_ii^qs)              | 0.5 (docs/theory.md §10, A) |
/// | gain          | one absolute gain g for every cell (overrides)  | unset                  |
/// | gains         | one absolute gain g_i per cell (overrides)      | unset                  |
/// | sign          | σ for every cell; unset: σ_i = −sign(G_ii^qs)   | unset (docs/theory.md §4)   |
/// | signs         | one σ_i per cell (overrides sign)               | unset                  |
/// | zetas         | one ζ_i per cell (overrides zeta)               | unset                  |
// clang-format on
struct ResonantBankSpec {
  double fc_hz = 500.0;
  double zeta = 0.1;
  double gain_fraction = 0.5;
  std::optional<double> gain;
  std::optional<double> sign;
  std::vector<double> gains;
  std::vector<double> signs;
  std::vector<double> zetas;
  /// @throws std::invalid_argument naming the field.
  void Validate() const;
  bool operator==(const ResonantBankSpec&) const = default;
};

/// The loop signs σ_i of `spec` for `plant`: `signs` if given, else `sign` for every cell, else
/// the sign rule σ_i = −sign(G_ii^qs) (control::DefaultSigns).
/// @throws std::invalid_argument if `signs` does not have one entry per cell, or the sign rule
///         needs a G_ii^qs that is zero or undefined.
Eigen::VectorXd ResolveSigns(const LoopPlant& plant, const ResonantBankSpec& spec);

/// The bank of `spec` for `plant`: cell i gets ResonantLowPass{σ_i, g_i, ζ, 2π f_c}.
/// @throws std::invalid_argument if the spec is invalid, or if G_ii^qs is needed (for the
///         gain fraction or the sign rule) and is zero or undefined.
ControllerBank MakeResonantBank(const LoopPlant& plant, const ResonantBankSpec& spec);

}  // namespace metabeam::control
