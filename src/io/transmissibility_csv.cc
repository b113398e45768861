#include "metabeam/io/transmissibility_csv.h"

#include <fmt/format.h>

#include <stdexcept>

namespace metabeam::io {

std::string TransmissibilityCsvHeader() { return "f_hz,ol_re,ol_im,cl_re,cl_im\n"; }

void AppendTransmissibilityCsvRows(const analysis::Transmissibility& ol,
                                   const analysis::Transmissibility& cl, int k, std::string* out) {
  if (ol.grid.size() != cl.grid.size() || ol.ratio.rows() != ol.grid.size() ||
      cl.ratio.rows() != cl.grid.size() || ol.grid.omega() != cl.grid.omega()) {
    throw std::invalid_argument(
        "FormatTransmissibilityCsv(): open and closed loop must share one frequency grid.");
  }
  if (k < 0 || k >= ol.num_cells() || k >= cl.num_cells()) {
    throw std::invalid_argument(fmt::format(
        "FormatTransmissibilityCsv(): sensor must be in 1…{}; got {}.", ol.num_cells(), k + 1));
  }
  const Eigen::VectorXd f = ol.grid.hz();
  for (Eigen::Index i = 0; i < f.size(); ++i) {
    fmt::format_to(std::back_inserter(*out), "{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}\n", f[i],
                   ol.ratio(i, k).real(), ol.ratio(i, k).imag(), cl.ratio(i, k).real(),
                   cl.ratio(i, k).imag());
  }
}

std::string FormatTransmissibilityCsv(const analysis::Transmissibility& ol,
                                      const analysis::Transmissibility& cl, int k) {
  std::string out = TransmissibilityCsvHeader();
  AppendTransmissibilityCsvRows(ol, cl, k, &out);
  return out;
}

}  // namespace metabeam::io
