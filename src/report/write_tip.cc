// The tip/base transmissibility in the report's files.

#include <fmt/format.h>

#include <cmath>
#include <string>
#include <vector>

#include "metabeam/study/json.h"
#include "report/internal/figure_kit.h"
#include "report/internal/tip.h"

namespace metabeam::report::internal {

void AddTipJson(const Study& s, nlohmann::json& summary) {
  using nlohmann::json;
  if (s.tip) {
    json targets = json::array();
    for (size_t k = 0; k < s.targets.size(); ++k) {
      const TargetStudy& t = s.targets[k];
      json e = {{"fc_hz", t.fc_hz}, {"stable", t.stable}};
      if (t.stable) e["tip"] = study::BandgapJson(s.tip->metrics[k]);
      targets.push_back(e);
    }
    summary["tip"] = {{"quantity", "a_tip/a_base"}, {"targets", targets}};
  }
  if (const sysid::ExperimentResult* e = study::BaseExcitedExperiment(s)) {
    const sysid::TipResult& t = *e->tip;
    summary["base_experiment"] = {
        {"rms_db_error", t.end_to_end.rms_db_error},
        {"max_db_error", t.end_to_end.max_db_error},
        {"coherent_fraction", t.end_to_end.coherent_fraction()},
        {"against_continuous_rms_db", t.against_continuous.rms_db_error},
        {"digital_depth_db", t.digital_bandgap.depth_db},
        {"continuous_depth_db", t.continuous_bandgap.depth_db},
        {"accelerometer_fs_hz", t.readings.fs_hz},
        {"saturation_count", e->record.saturation.total()},
    };
  } else if (!s.base_experiment_message.empty()) {
    summary["base_experiment"] = {{"status", s.base_experiment_message}};
  }
}

void PutTipData(const Study& s, ReportFolder& folder) {
  if (s.tip) {
    const Eigen::VectorXd f = s.grid.hz(), open = DbOf(s.tip->open);
    std::vector<std::string> names = {"f_hz", "open_db"};
    std::vector<Eigen::VectorXd> keep;
    keep.reserve(s.targets.size() + 1);
    if (s.tip->project.size() > 0) {
      names.push_back("project_db");
      keep.push_back(DbOf(s.tip->project));
    }
    for (size_t k = 0; k < s.targets.size(); ++k) {
      if (!s.targets[k].stable) continue;
      names.push_back(fmt::format("closed_db_fc{:g}", s.targets[k].fc_hz));
      keep.push_back(DbOf(s.tip->targets[k]));
    }
    std::vector<const Eigen::VectorXd*> cols = {&f, &open};
    for (const auto& c : keep) cols.push_back(&c);
    folder.Put("tip.csv", Columns(names, cols));
  }
  if (const sysid::ExperimentResult* e = study::BaseExcitedExperiment(s)) {
    const sysid::TipResult& t = *e->tip;
    const Eigen::VectorXd est = DbOf(t.estimated), dig = DbOf(t.digital), con = DbOf(t.continuous),
                          open = DbOf(t.open_loop);
    folder.Put("base_experiment.csv", Columns({"f_hz", "estimated_db", "digital_db",
                                               "continuous_db", "open_db", "coherence"},
                                              {&e->f_hz, &est, &dig, &con, &open, &t.coherence}));
  }
}

void AppendTipArrays(const Study& s, std::vector<io::MatArray>* arrays) {
  if (s.tip) {
    arrays->push_back(Complex("tip_open", s.tip->open));
    if (s.tip->project.size() > 0) arrays->push_back(Complex("tip_project", s.tip->project));
    // One column per target, NaN where it has no stable design.
    const Eigen::Index F = s.tip->open.size(), T = static_cast<Eigen::Index>(s.targets.size());
    Eigen::MatrixXcd closed =
        Eigen::MatrixXcd::Constant(F, T, std::complex<double>(std::nan(""), std::nan("")));
    for (Eigen::Index k = 0; k < T; ++k)
      if (s.tip->targets[static_cast<size_t>(k)].size() == F)
        closed.col(k) = s.tip->targets[static_cast<size_t>(k)];
    arrays->push_back(Complex("tip_closed", closed));
  }
  if (const sysid::ExperimentResult* e = study::BaseExcitedExperiment(s)) {
    const sysid::TipResult& t = *e->tip;
    arrays->push_back(Real("base_experiment_f_hz", e->f_hz));
    arrays->push_back(Complex("base_experiment_estimated", t.estimated));
    arrays->push_back(Complex("base_experiment_digital", t.digital));
    arrays->push_back(Complex("base_experiment_continuous", t.continuous));
    arrays->push_back(Complex("base_experiment_open", t.open_loop));
    arrays->push_back(Real("base_experiment_coherence", t.coherence));
  }
}

}  // namespace metabeam::report::internal
