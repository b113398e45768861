#pragma once
/// @file
/// Results as JSON, in the layouts every front end writes (the CLI's `--json` files, the
/// report's summary.json, and later the Python package's dictionaries). One home for each
/// layout, so that a number is spelled the same wherever it appears.

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "metabeam/analysis/bandgap.h"
#include "metabeam/control/stability.h"

namespace metabeam::study {

/// A real vector as a JSON array of numbers.
nlohmann::json VectorJson(const Eigen::VectorXd& v);

/// A real matrix as a JSON array of rows.
nlohmann::json MatrixRowsJson(const Eigen::MatrixXd& m);

/// Complex poles as a JSON array of [re, im] pairs.
nlohmann::json PolesJson(const Eigen::VectorXcd& poles);

/// The gain scale limit, or null where there is none (an unstable open loop, all gains 0).
/// For kUnbounded it is the largest scale tried, a lower bound on the limit.
nlohmann::json GainScaleJson(const control::GainLimit& limit);

/// Bandgap metrics as JSON: depth, where, and per threshold the band's edges, mean, relative
/// width, spillover, whether it reaches a grid end, and the lightly damped poles inside (null
/// fields for a band that is not found). `run`, `design` and `sweep` write this layout.
nlohmann::json BandgapJson(const analysis::BandgapMetrics& m);

}  // namespace metabeam::study
