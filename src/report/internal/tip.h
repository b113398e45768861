#pragma once
// The tip/base transmissibility in the report's files (Study::tip and the base-excited
// experiment): summary.json keys, tip.csv, base_experiment.csv and data.mat arrays.

#include <nlohmann/json.hpp>
#include <vector>

#include "metabeam/io/mat_arrays.h"
#include "metabeam/report/report.h"

namespace metabeam::report::internal {

// summary.json: "tip" (per target: depth and bands of a_tip/a_b) and "base_experiment".
void AddTipJson(const Study& s, nlohmann::json& summary);
// tip.csv (the grid: open, the project's controller, each target's design, in dB) and
// base_experiment.csv (the estimate's bins), each where its data exist.
void PutTipData(const Study& s, ReportFolder& folder);
// data.mat: tip_open, tip_project, tip_closed (grid × targets) and base_experiment_*.
void AppendTipArrays(const Study& s, std::vector<io::MatArray>* arrays);

}  // namespace metabeam::report::internal
