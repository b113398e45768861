// The data behind the figures of the paper's explanations (study/paper.h), as CSV.

#include <fmt/format.h>

#include <string>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "report/internal/figure_kit.h"
#include "report/internal/figures_paper.h"

namespace metabeam::report::internal {

void PutPaperData(const Study& s, ReportFolder& folder) {
  const Eigen::VectorXd f = s.grid.hz();
  const study::PaperStudy& p = s.paper;
  if (p.mechanism) {
    std::vector<std::string> names = {"f_hz"};
    std::vector<Eigen::VectorXd> keep;
    keep.reserve(4 * p.mechanism->cases.size());
    for (const study::CouplingCase& c : p.mechanism->cases) {
      const std::string x = fmt::format("x{:g}", c.factor);
      for (const char* term : {"alpha", "cbeta", "d"})
        names.push_back(fmt::format("{}_db_{}", term, x));
      names.push_back("ratio_db_" + x);
      keep.push_back(DbOf(c.alpha));
      keep.push_back(DbOf(c.c_beta));
      keep.push_back(DbOf(c.D));
      keep.push_back(-DbOf(c.D));
    }
    std::vector<const Eigen::VectorXd*> cols = {&f};
    for (const auto& k : keep) cols.push_back(&k);
    folder.Put("mechanism.csv", Columns(names, cols));
  }
  if (!p.gain_study.empty()) {
    std::string csv =
        "fc_hz,configuration,cells,stable,scale,mean_ratio_db,mean_response_db,"
        "mean_tip_db,mean_rms_db\n";
    for (const study::GainStudyTarget& t : p.gain_study) {
      if (!t.found) continue;
      for (const study::GainStudyCase& c : t.cases) {
        std::string cells;
        for (int cell : c.cells) cells += fmt::format("{}{}", cells.empty() ? "" : " ", cell);
        csv += fmt::format("{:.17g},{},{},{},{:.17g}", t.fc_hz, c.label, cells, c.stable ? 1 : 0,
                           t.scale);
        for (size_t m = 0; m < c.mean_db.size(); ++m) {
          const bool has = c.stable && c.attenuation_db[m].size() > 0;
          csv += has ? fmt::format(",{:.17g}", c.mean_db[m]) : std::string(",nan");
        }
        csv += "\n";
      }
    }
    folder.Put("gain_study.csv", csv);
  }
  if (!p.dips.empty()) {
    std::vector<std::string> names = {"f_hz"};
    std::vector<Eigen::VectorXd> keep;
    keep.reserve(2 * p.dips.size());
    for (const study::HighPassDip& d : p.dips) {
      names.push_back(fmt::format("loop_db_fc{:g}", d.fc_hz));
      names.push_back(fmt::format("loop_ideal_db_fc{:g}", d.fc_hz));
      keep.push_back(DbOf(d.loop));
      keep.push_back(DbOf(d.loop_ideal));
    }
    std::vector<const Eigen::VectorXd*> cols = {&f};
    for (const auto& k : keep) cols.push_back(&k);
    folder.Put("highpass_dip.csv", Columns(names, cols));
  }
  if (s.graded && s.graded->uniform.designed()) {
    const Eigen::VectorXd open_db =
        DbOf(analysis::OpenLoopTransmissibility(s.loop_open, s.project.analysis.excitation - 1)
                 .EndToEnd());
    std::vector<std::string> names = {"f_hz", "open_db", "uniform_closed_db"};
    std::vector<Eigen::VectorXd> keep = {open_db + s.graded->uniform.result.attenuation_db};
    if (s.graded->graded.designed()) {
      names.push_back("graded_closed_db");
      keep.push_back(open_db + s.graded->graded.result.attenuation_db);
    }
    std::vector<const Eigen::VectorXd*> cols = {&f, &open_db};
    for (const auto& k : keep) cols.push_back(&k);
    folder.Put("graded.csv", Columns(names, cols));
  }
  if (p.two_bands) {
    std::vector<std::string> names = {"f_hz"};
    std::vector<const Eigen::VectorXd*> cols = {&f};
    for (const study::TwoBandCase& c : p.two_bands->cases) {
      if (!c.stable) continue;
      names.push_back(fmt::format("a_db_flow{:.6g}", c.f_low_hz));
      cols.push_back(&c.attenuation_db);
    }
    if (p.two_bands->low_alone.stable) {
      names.push_back("a_db_low_group_alone");
      cols.push_back(&p.two_bands->low_alone.attenuation_db);
    }
    if (p.two_bands->high_alone.stable) {
      names.push_back("a_db_high_group_alone");
      cols.push_back(&p.two_bands->high_alone.attenuation_db);
    }
    folder.Put("two_bands.csv", Columns(names, cols));
  }
  if (!p.trend.empty()) {
    std::string csv = "sensor,high_pass_hz,fc_hz,stable,depth_db,mean_db,width_hz\n";
    for (const study::TrendCurve& c : p.trend) {
      const char* which = c.high_pass_hz == 0.0 ? "ideal" : "high_pass";
      for (const study::TrendPoint& q : c.points) {
        csv += q.stable ? fmt::format("{},{:.17g},{:.17g},1,{:.17g},{:.17g},{:.17g}\n", which,
                                      c.high_pass_hz, q.fc_hz, q.depth_db, q.mean_db, q.width_hz)
                        : fmt::format("{},{:.17g},{:.17g},0,nan,nan,nan\n", which, c.high_pass_hz,
                                      q.fc_hz);
      }
    }
    folder.Put("trend.csv", csv);
  }
}

}  // namespace metabeam::report::internal
