#include "metabeam/study/json.h"

#include <vector>

namespace metabeam::study {

using nlohmann::json;

json VectorJson(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

json MatrixRowsJson(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    json row = json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(row);
  }
  return rows;
}

json PolesJson(const Eigen::VectorXcd& poles) {
  json out = json::array();
  for (const auto& p : poles) out.push_back({p.real(), p.imag()});
  return out;
}

json GainScaleJson(const control::GainLimit& limit) {
  const bool none = limit.status == control::GainLimitStatus::kUnstableAtZero ||
                    limit.status == control::GainLimitStatus::kZeroGains ||
                    limit.status == control::GainLimitStatus::kInsufficientData;
  return none ? json(nullptr) : json(limit.scale_limit);
}

json BandgapJson(const analysis::BandgapMetrics& m) {
  json j;
  j["depth_db"] = m.depth_db;
  j["f_depth_hz"] = m.f_depth_hz;
  j["bands"] = json::array();
  for (const analysis::Band& b : m.bands) {
    json e;
    e["threshold_db"] = b.threshold_db;
    e["found"] = b.found;
    e["valid"] = b.valid();
    e["depth_db"] = m.depth_db;
    e["f_depth_hz"] = m.f_depth_hz;
    if (b.found) {
      Eigen::VectorXcd light(static_cast<Eigen::Index>(b.light_poles.size()));
      for (size_t k = 0; k < b.light_poles.size(); ++k)
        light(static_cast<Eigen::Index>(k)) = b.light_poles[k];
      e.update({{"f_lo_hz", b.f_lo_hz},
                {"f_hi_hz", b.f_hi_hz},
                {"mean_db", b.mean_db},
                {"rel_width", b.rel_width},
                {"spillover_db", b.spillover_db},
                {"f_spillover_hz", b.f_spillover_hz},
                {"open_lo", b.open_lo},
                {"open_hi", b.open_hi},
                {"light_poles", PolesJson(light)}});
    } else {
      for (const char* k : {"f_lo_hz", "f_hi_hz", "mean_db", "rel_width", "spillover_db"})
        e[k] = nullptr;
    }
    j["bands"].push_back(e);
  }
  return j;
}

}  // namespace metabeam::study
