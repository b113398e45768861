#include "metabeam/io/transmissibility_csv.h"

#include <fmt/format.h>

#include <complex>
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

std::string FormatDecompositionCsv(const analysis::Decomposition& d, int k) {
  const int n = static_cast<int>(d.D.cols()) + 1;
  if (k < 1 || k >= n) {
    throw std::invalid_argument(fmt::format(
        "FormatDecompositionCsv(): the sensor must be in 2…{} (α, β and D are of x_k/x_1); got "
        "{}.",
        n, k + 1));
  }
  // β_k exists for C2 = c I only; otherwise the controllers' term (Cβ)_k takes its columns.
  const bool beta = d.has_beta();
  std::string out = beta ? "f_hz,alpha_re,alpha_im,beta_re,beta_im,d_re,d_im\n"
                         : "f_hz,alpha_re,alpha_im,cbeta_re,cbeta_im,d_re,d_im\n";
  const Eigen::VectorXd f = d.grid.hz();
  for (Eigen::Index i = 0; i < f.size(); ++i) {
    const std::complex<double> a = d.alpha(i, k - 1),
                               b = beta ? d.beta(i, k - 1) : d.c_beta(i, k - 1), D = d.D(i, k - 1);
    fmt::format_to(std::back_inserter(out),
                   "{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}\n", f[i], a.real(),
                   a.imag(), b.real(), b.imag(), D.real(), D.imag());
  }
  return out;
}

}  // namespace metabeam::io
