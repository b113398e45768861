#include "metabeam/io/frf_csv.h"

#include <fmt/format.h>

namespace metabeam::io {

std::string FormatFrfCsv(const lti::FrequencyResponse& response) {
  const auto& outs = response.output_names();
  const auto& ins = response.input_names();
  std::string text = "f_hz";
  for (const auto& o : outs) {
    for (const auto& i : ins) text += fmt::format(",re({0}/{1}),im({0}/{1})", o, i);
  }
  text += '\n';
  const Eigen::VectorXd hz = response.grid().hz();
  for (int k = 0; k < response.num_frequencies(); ++k) {
    text += fmt::format("{:.17g}", hz(k));
    const auto G = response.Matrix(k);
    for (Eigen::Index r = 0; r < G.rows(); ++r) {
      for (Eigen::Index c = 0; c < G.cols(); ++c)
        text += fmt::format(",{:.17g},{:.17g}", G(r, c).real(), G(r, c).imag());
    }
    text += '\n';
  }
  return text;
}

}  // namespace metabeam::io
