// Writing FRF matrices as MAT v5 files in the frd layout (metabeam/io/frf_mat.h).

#include <fmt/format.h>
#include <matio.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "io/internal/mat_handle.h"
#include "metabeam/io/frf_mat.h"

namespace metabeam::io {
namespace {

using internal::MatVar;
using Writer = internal::MatWriter;

void WriteVariables(const FrfMatrix& m, mat_t* mat, const std::string& path) {
  Writer w(mat, path);
  const auto& G = m.response;
  const auto p = static_cast<size_t>(G.num_outputs()), nm = static_cast<size_t>(G.num_inputs()),
             F = static_cast<size_t>(G.num_frequencies());
  const Eigen::VectorXd hz = G.grid().hz();
  w.Put(Writer::Doubles("Frequency", F, 1, hz.data()), "Frequency");

  // FrequencyResponse::data() is already in MATLAB's column-major p×m×F order.
  std::vector<double> re(p * nm * F), im(p * nm * F);
  for (size_t e = 0; e < re.size(); ++e) {
    re[e] = G.data()[e].real();
    im[e] = G.data()[e].imag();
  }
  mat_complex_split_t split{re.data(), im.data()};
  size_t dims[3] = {p, nm, F};
  w.Put(MatVar(Mat_VarCreate("ResponseData", MAT_C_DOUBLE, MAT_T_DOUBLE, 3, dims, &split,
                             MAT_F_COMPLEX)),
        "ResponseData");
  w.Put(Writer::Text("FrequencyUnit", "Hz"), "FrequencyUnit");

  for (const auto* side : {&m.inputs, &m.outputs}) {
    const bool in = side == &m.inputs;
    std::vector<std::string> names, units;
    std::vector<double> nodes, dirs;
    for (const auto& c : *side) {
      names.push_back(c.name);
      units.push_back(c.unit);
      nodes.push_back(c.node);
      dirs.push_back(c.direction);
    }
    const char* name_var = in ? "InputName" : "OutputName";
    const char* unit_var = in ? "InputUnit" : "OutputUnit";
    const char* node_var = in ? "InputNode" : "OutputNode";
    const char* dir_var = in ? "InputDirection" : "OutputDirection";
    w.Put(Writer::Texts(name_var, names), name_var);
    w.Put(Writer::Texts(unit_var, units), unit_var);
    w.Put(Writer::Doubles(node_var, nodes.size(), 1, nodes.data()), node_var);
    w.Put(Writer::Doubles(dir_var, dirs.size(), 1, dirs.data()), dir_var);
  }
  w.Put(Writer::Text("FunctionType", ToString(m.function)), "FunctionType");
}

}  // namespace

void WriteFrfMat(const FrfMatrix& m, const std::string& path) {
  try {
    m.Validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("WriteFrfMat(): {} (file {})", e.what(), path));
  }
  const auto& G = m.response;
  if (G.num_outputs() == 0 || G.num_inputs() == 0 || G.num_frequencies() == 0) {
    throw std::invalid_argument(fmt::format(
        "WriteFrfMat(): the matrix must have at least one output, input and frequency; got "
        "{}×{}×{} (file {}).",
        G.num_outputs(), G.num_inputs(), G.num_frequencies(), path));
  }
  internal::WriteMat5Atomically(path, "WriteFrfMat()", "WriteFrfMat (frd layout)",
                                [&](mat_t* mat) { WriteVariables(m, mat, path); });
}

}  // namespace metabeam::io
