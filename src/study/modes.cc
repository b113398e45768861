#include "metabeam/study/modes.h"

#include <algorithm>
#include <cmath>

#include "metabeam/study/json.h"

namespace metabeam::study {

using nlohmann::json;

QuasiStaticSummary SummarizeQuasiStaticGain(const Eigen::MatrixXd& qs) {
  QuasiStaticSummary s;
  s.gain.resize(static_cast<size_t>(qs.rows()));
  for (Eigen::Index i = 0; i < qs.rows(); ++i)
    for (Eigen::Index j = 0; j < qs.cols(); ++j) s.gain[i].push_back(qs(i, j));
  if (qs.size() == 0) return s;
  const Eigen::VectorXd diag = qs.diagonal();
  s.collocated_min = diag.minCoeff();
  s.collocated_max = diag.maxCoeff();
  for (Eigen::Index i = 0; i < qs.rows(); ++i)
    for (Eigen::Index j = 0; j < qs.cols(); ++j)
      if (i != j) s.largest_cross = std::max(s.largest_cross, std::abs(qs(i, j)));
  s.cross_ratio = s.largest_cross / diag.cwiseAbs().maxCoeff();
  return s;
}

json ModesJson(const beam::Twin& twin) {
  json j;
  j["cells"] = twin.spec.num_cells();
  std::vector<double> centers_mm;
  for (double c : twin.spec.cell_centers) centers_mm.push_back(c * 1e3);
  j["centers_mm"] = centers_mm;
  j["num_dofs"] = twin.num_dofs;
  j["frequencies_hz"] = VectorJson(twin.frequencies_hz);
  j["damping"] = VectorJson(twin.damping);
  j["qs_gain"] = MatrixRowsJson(twin.quasi_static_gain);
  j["mechanical_static_gain_c_per_v"] = MatrixRowsJson(twin.mechanical_static_gain);
  j["slope_difference"] = MatrixRowsJson(twin.slope_difference);
  j["patch_capacitance_f"] = twin.patch_capacitance;
  j["sensor"] = {{"passband_gain_v_per_c", twin.sensor.passband_gain()},
                 {"high_pass_corner_hz", twin.sensor.high_pass_corner_hz()},
                 {"low_pass_corner_hz", twin.sensor.low_pass_corner_hz()}};
  j["actuator_gain"] = twin.actuator_gain;
  return j;
}

json PlantModesJson(const lti::Plant& plant, const std::string& path) {
  json j;
  j["plant_file"] = path;
  j["cells"] = plant.num_cells();
  j["num_states"] = plant.state_space().num_states();
  json f = json::array(), zeta = json::array(), kind = json::array();
  for (const lti::PoleMode& m : lti::PolesAsModes(plant.state_space().Poles())) {
    f.push_back(m.f_hz);
    zeta.push_back(m.zeta);
    kind.push_back(m.kind());
  }
  j["frequencies_hz"] = f;
  j["damping"] = zeta;
  j["kind"] = kind;
  j["qs_gain"] = MatrixRowsJson(plant.QuasiStaticLoopGain());
  j["qs_gain_declared"] = plant.declared_quasi_static_gain().has_value();
  return j;
}

}  // namespace metabeam::study
