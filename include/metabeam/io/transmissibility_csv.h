#pragma once
/// @file
/// Transmissibility as CSV.

#include <string>

#include "metabeam/analysis/closed_loop.h"

namespace metabeam::io {

/// CSV with header `f_hz,ol_re,ol_im,cl_re,cl_im` and one row per grid point: the open- and
/// closed-loop ratio x_k/x_j (column `k` of both ratios, 0-based), printed with 17 significant
/// digits so that the values round-trip.
/// @throws std::invalid_argument if the two are on different grids or k is out of range.
std::string FormatTransmissibilityCsv(const analysis::Transmissibility& open_loop,
                                      const analysis::Transmissibility& closed_loop, int k);

/// The header line of FormatTransmissibilityCsv, with its newline.
std::string TransmissibilityCsvHeader();

/// Appends FormatTransmissibilityCsv's rows (without the header) for these two to `out`: the
/// rows of a piece of a grid, so that a long grid can be written piece by piece.
/// @throws as FormatTransmissibilityCsv.
void AppendTransmissibilityCsvRows(const analysis::Transmissibility& open_loop,
                                   const analysis::Transmissibility& closed_loop, int k,
                                   std::string* out);

/// CSV of the α/β/D decomposition (analysis::Decompose) for sensor `k` (0-based, 1…n−1):
/// header `f_hz,alpha_re,alpha_im,beta_re,beta_im,d_re,d_im` and one row per grid point, with
/// 17 significant digits. D_k = α_k − c β_k, so x_k/x_1 = 1/D_k. Where cells 2…n have different
/// controllers β_k does not exist, and the header is
/// `f_hz,alpha_re,alpha_im,cbeta_re,cbeta_im,d_re,d_im` with the controllers' term (Cβ)_k.
/// @throws std::invalid_argument if k is not a sensor 2…n (naming it 1-based).
std::string FormatDecompositionCsv(const analysis::Decomposition& d, int k);

}  // namespace metabeam::io
