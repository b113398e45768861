#pragma once
/// @file
/// The controller bank as the target runs it (docs/theory.md §7): every cell's biquad, in double
/// and in fixed point, written as a JSON document for tools and as a self-contained C99 header for
/// the firmware.
///
/// Both outputs use H(z) = (b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²) with a0 = 1 implied,
/// realized in transposed direct form II exactly as BiquadDouble and BiquadFixed run it:
///
///     y     = b0 x + s1
///     s1[+] = b1 x − a1 y + s2
///     s2[+] = b2 x − a2 y
///
/// The bank computes u_i = C_i(y_i), cell by cell; the loop u = d − C y (docs/theory.md §4) takes
/// the minus sign itself, and the actuation is applied `delay_samples` samples after y was read.

#include <string>
#include <vector>

#include "metabeam/control/resonant_low_pass.h"
#include "metabeam/digital/biquad.h"

namespace metabeam::digital {

/// One cell's controller as the target runs it.
struct ExportedCell {
  std::string name;              ///< the cell's name, e.g. "C1"
  control::ResonantLowPass law;  ///< the continuous law it came from (σ, g, ζ, ω_c in rad/s)
  Biquad biquad;                 ///< its double-precision coefficients (a0 = 1)
};

/// A bank of per-cell biquads with what the target needs to run them.
///
/// | field         | meaning                                                   | unit    |
/// |---------------|-----------------------------------------------------------|---------|
/// | fs_hz         | the sample rate of every biquad                           | Hz      |
/// | method        | how the continuous laws were discretized                  |         |
/// | delay_samples | samples between reading y and applying u (≥ 0)            | samples |
/// | fixed         | the formats and rounding of the fixed-point implementation|         |
/// | cells         | one entry per cell, in the order of the plant's inputs    |         |
/// | source        | free text (e.g. the project file), written into both outputs |      |
struct ControllerExport {
  double fs_hz = 10000.0;
  Discretization method = Discretization::kTustinPrewarp;
  int delay_samples = 1;
  FixedPointSpec fixed;
  std::vector<ExportedCell> cells;
  std::string source;
};

/// The export of `laws`: each law discretized with Discretize(law, fs_hz, method), the cells
/// named "C1" … "Cn" in the order given.
/// @throws std::invalid_argument if `laws` is empty, delay_samples < 0, a format of `fixed` is
///         invalid, a law cannot be discretized (see Discretize), or a coefficient does not fit
///         the coefficient format (see AnalyzeQuantization).
ControllerExport MakeControllerExport(const std::vector<control::ResonantLowPass>& laws,
                                      double fs_hz, Discretization method, int delay_samples,
                                      const FixedPointSpec& fixed, std::string source = {});

/// The export as a pretty-printed JSON document (format "metabeam-controller-bank", version 1):
///
///     { "format": "metabeam-controller-bank", "version": 1,
///       "convention": "H(z) = (b0 + b1 z^-1 + b2 z^-2)/(1 + a1 z^-1 + a2 z^-2); transposed
///                      direct form II",
///       "fs_hz": 10000.0, "discretization": "tustin_prewarp", "delay_samples": 1, "source": "…",
///       "fixed_point": { "coefficients": {"word": 32, "fraction": 29},
///                        "signals": {"word": 32, "fraction": 27}, "rounding": "nearest" },
///       "cells": [ { "name": "C1",
///                    "law": {"sign": -1, "gain": …, "zeta": …, "fc_hz": …, "omega_c_rad_s": …},
///                    "double": {"b0": …, "b1": …, "b2": …, "a1": …, "a2": …},
///                    "fixed": {"b0": <int>, …, "a2": <int>},
///                    "quantization": { "max_coefficient_error": …, "pole_displacement": …,
///                                      "stable": true, "output_error_bound": … } } ] }
///
/// Doubles are written in the shortest form that reads back to the same bits. "fixed" holds
/// BiquadFixed::integer_coefficients() (value = integer · 2^−fraction); "quantization" is
/// AnalyzeQuantization(), with "output_error_bound" null when the quantized filter is unstable
/// (the bound is infinite). Strings that are not valid UTF-8 have the bad bytes replaced by U+FFFD.
/// @throws std::invalid_argument if the export is inconsistent (no cells, fs_hz <= 0 or not
///         finite, delay_samples < 0, a non-finite coefficient, an invalid format) or a
///         coefficient does not fit the coefficient format.
std::string ControllerExportJson(const ControllerExport& e);

/// The export as a self-contained C99 header (only <stddef.h> and <stdint.h>; no 128-bit
/// integers, no floating point in the fixed-point path). It defines
///
/// | symbol                                  | what                                         |
/// |-----------------------------------------|----------------------------------------------|
/// | METABEAM_BANK_CELLS                     | n                                            |
/// | METABEAM_BANK_FS_HZ                     | the sample rate, Hz (a double literal)       |
/// | METABEAM_BANK_DELAY_SAMPLES             | delay_samples                                |
/// | METABEAM_BANK_{COEFF,SIGNAL}_{WORD,FRACTION} | the fixed-point formats                 |
/// | METABEAM_BANK_ROUNDING_NEAREST          | 1: round to nearest; 0: truncate (floor)     |
/// | metabeam_bank_coeffs[n][5]              | b0 b1 b2 a1 a2 as doubles ("%.17g": exact)   |
/// | metabeam_bank_coeffs_q[n][5]            | integers: int32_t for a word ≤ 32, else int64_t |
/// | metabeam_bank_state(_q)                 | zero-initializable holders of the states     |
/// | metabeam_biquad_step(c, s, x)           | one double sample, as BiquadDouble::Step     |
/// | metabeam_biquad_step_q(q, s, x, sat)    | one integer sample, as BiquadFixed::Step     |
/// | metabeam_bank_step(y, u, state)         | u_i = C_i(y_i) for every cell, double        |
/// | metabeam_bank_step_q(y, u, state, sat)  | the same in fixed point                      |
///
/// metabeam_biquad_step_q takes x as an integer in the signal format (x · 2^−fraction signal
/// units) and returns y likewise; it saturates x to the signal word, rounds each accumulator as
/// BiquadFixed does (nearest: add 2^(f_c − 1), then floor; truncate: floor) and saturates y
/// and both states, counting every saturation like BiquadFixed::saturations() (the int32_t
/// counter stops at INT32_MAX; pass NULL not to count). Products and sums are int64_t: the export
/// checks that no accumulator can exceed INT64_MAX for any input and states in the signal word,
/// i.e. with X = 2^(w_s − 1) that for every cell
///
///     |q_b0| X + X 2^f_c,   (|q_b1| + |q_a1|) X + X 2^f_c,   (|q_b2| + |q_a2|) X
///
/// plus 2^(f_c − 1) when rounding to nearest are all ≤ 2^63 − 1
/// (w_s the signal word, f_c the coefficient fraction). The double path matches
/// BiquadDouble::Step to the bit when neither side fuses multiply-adds (GCC's ISO C mode does
/// not; the header disables contraction for Clang).
/// @throws std::invalid_argument for an inconsistent export (as ControllerExportJson) and if
///         an accumulator can exceed 64 bits, naming the cell and the formats.
std::string ControllerExportCHeader(const ControllerExport& e);

}  // namespace metabeam::digital
