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
/// | fcs_hz        | one f_c,i per cell (overrides fc_hz)            | unset                  |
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
  std::vector<double> fcs_hz;
  /// The frequency the band metrics refer to: fc_hz, or with one f_c per cell their geometric
  /// mean (docs/theory.md §5.6; assumption: a graded array's band centre on a log scale).
  double ReferenceFcHz() const;
  /// zeta, or with one ζ per cell their mean (what a summary line shows).
  double ReferenceZeta() const;
  /// @throws std::invalid_argument naming the field.
  void Validate() const;
  bool operator==(const ResonantBankSpec&) const = default;
};

/// The loop signs σ_i of `spec` for `plant`: `signs` if given, else `sign` for every cell, else
/// the sign rule σ_i = −sign(G_ii^qs) (control::DefaultSigns).
/// @throws std::invalid_argument if `signs` does not have one entry per cell, or the sign rule
///         needs a G_ii^qs that is zero or undefined.
Eigen::VectorXd ResolveSigns(const LoopPlant& plant, const ResonantBankSpec& spec);

/// The bank of `spec` for `plant`: cell i gets ResonantLowPass{σ_i, g_i, ζ_i, 2π f_c,i}.
/// @throws std::invalid_argument if the spec is invalid, or if G_ii^qs is needed (for the
///         gain fraction or the sign rule) and is zero or undefined.
ControllerBank MakeResonantBank(const LoopPlant& plant, const ResonantBankSpec& spec);

}  // namespace metabeam::control
