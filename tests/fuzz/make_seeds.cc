// Writes the generated part of the seed corpora: small valid files of each format produced by
// the library's own writers (FRF CSV, UFF 58 ASCII, MAT v5 plain and compressed, MAT v7.3 as
// its HDF5 part), for scripts/fuzz.sh --seed. Usage: fuzz_make_seeds CORPUS_FOLDER.

#include <matio.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include "metabeam/io/frf_csv.h"
#include "metabeam/io/frf_mat.h"
#include "metabeam/io/uff58.h"

namespace {

namespace fs = std::filesystem;
using metabeam::io::FrfMatrix;

// A p×m matrix on `f_hz` with distinct, non-round entries and named channels.
FrfMatrix Matrix(int p, int m, const std::vector<double>& f_hz, metabeam::io::FunctionType type) {
  Eigen::VectorXd f(static_cast<Eigen::Index>(f_hz.size()));
  for (size_t k = 0; k < f_hz.size(); ++k) f[static_cast<Eigen::Index>(k)] = f_hz[k];
  FrfMatrix r;
  std::vector<std::string> in, out;
  for (int j = 0; j < m; ++j) {
    in.push_back("Va" + std::to_string(j + 1));
    r.inputs.push_back({in.back(), j + 1, 3, "V"});
  }
  for (int i = 0; i < p; ++i) {
    out.push_back("Vs" + std::to_string(i + 1));
    r.outputs.push_back({out.back(), 101 + i, -3, "V"});
  }
  r.response =
      metabeam::lti::FrequencyResponse(metabeam::lti::FrequencyGrid::FromHz(f), p, m, in, out);
  for (int k = 0; k < static_cast<int>(f_hz.size()); ++k) {
    for (int i = 0; i < p; ++i) {
      for (int j = 0; j < m; ++j) {
        r.response(k, i, j) = {std::sin(1.0 + i + 3.0 * j + 7.0 * k),
                               1.0 / (3.0 + i + 2.0 * j + k)};
      }
    }
  }
  r.function = type;
  return r;
}

void Write(const fs::path& path, const std::string& bytes) {
  fs::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

std::string Read(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Copies every variable of a MAT file into a new one of another version or compression.
void Convert(const fs::path& from, const fs::path& to, mat_ft version, matio_compression z) {
  mat_t* in = Mat_Open(from.c_str(), MAT_ACC_RDONLY);
  mat_t* out = in == nullptr ? nullptr : Mat_CreateVer(to.c_str(), nullptr, version);
  if (out == nullptr) throw std::runtime_error("matio cannot convert " + from.string());
  bool ok = true;
  while (matvar_t* v = Mat_VarReadNext(in)) {
    ok = ok && Mat_VarWrite(out, v, z) == 0;
    Mat_VarFree(v);
  }
  Mat_Close(in);
  Mat_Close(out);
  if (!ok) throw std::runtime_error("matio cannot write " + to.string());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_FOLDER\n", argv[0]);
    return 2;
  }
  const fs::path corpus(argv[1]);
  using metabeam::io::FunctionType;
  const std::vector<std::pair<std::string, FrfMatrix>> matrices = {
      {"2x3_uneven", Matrix(2, 3, {0.5, 1.25, 7.0, 7.1, 1234.5678}, FunctionType::kFrf)},
      {"1x1_even", Matrix(1, 1, {10.0, 20.0, 30.0, 40.0}, FunctionType::kTransmissibility)},
      {"1x2_one_point", Matrix(1, 2, {100.0}, FunctionType::kPsd)},
  };
  const fs::path scratch = fs::temp_directory_path() / "metabeam-fuzz-seeds";
  fs::create_directories(scratch);
  for (const auto& [name, m] : matrices) {
    Write(corpus / "frf_csv" / ("gen_" + name + ".csv"), metabeam::io::FormatFrfCsv(m));
    Write(corpus / "frf_csv" / ("gen_" + name + "_headerless.csv"),
          metabeam::io::FormatFrfCsv(m.response));
    Write(corpus / "uff58" / ("gen_" + name + ".uff"),
          metabeam::io::FormatUff58(metabeam::io::FrfRecords(m)));
    const fs::path v5 = corpus / "mat5" / ("gen_" + name + ".mat");
    fs::create_directories(v5.parent_path());
    metabeam::io::WriteFrfMat(m, v5.string());
    Convert(v5, corpus / "mat5" / ("gen_" + name + "_zlib.mat"), MAT_FT_MAT5, MAT_COMPRESSION_ZLIB);
    // The v7.3 target takes the file from byte 512 on (fuzz_mat73.cc).
    const fs::path v73 = scratch / (name + ".mat");
    Convert(v5, v73, MAT_FT_MAT73, MAT_COMPRESSION_NONE);
    Write(corpus / "mat73" / ("gen_" + name + ".h5"), Read(v73).substr(512));
  }
  fs::remove_all(scratch);
  return 0;
}
