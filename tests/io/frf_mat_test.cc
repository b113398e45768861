#include "metabeam/io/frf_mat.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <matio.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "metabeam/io/atomic_file.h"
#include "testing/errors.h"
#include "testing/frf_expect.h"
#include "testing/temp_dir.h"

namespace metabeam::io {
namespace {

namespace fs = std::filesystem;

// Scale conversions (kHz, rpm) round once or twice; a few ulps is all they may lose.
constexpr double kUnitTolerance = 1e-14;
// numpy sums pairwise, we sum in order: the checksums of the scipy test agree to rounding.
constexpr double kChecksumTolerance = 1e-12;

// A fresh folder per test and process.
struct MatDir : testing::TempDir {
  MatDir() : testing::TempDir("metabeam_frf_mat") {}
};

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// The matrix of the round trips: 2 outputs × 3 inputs on an uneven grid, every entry distinct
// and none a short decimal, with names, units, node and direction ids and a function type.
FrfMatrix MatSample() {
  FrfMatrix m;
  m.response = testing::SampleResponse("Vs1", "w_tip");
  m.outputs = {{"Vs1", 101, 3, "V"}, {"w_tip", 102, -3, "m"}};
  m.inputs = {{"Va1", 1, 0, "V"}, {"Va2", 2, 0, "V"}, {"F", 7, 1, "N"}};
  m.function = FunctionType::kTransmissibility;
  return m;
}

using testing::ExpectIdentical;

// MAT v5 bytes built by hand from the format's definition (MathWorks, "MAT-File Format", the
// data-element and miMATRIX sections), independently of matio, to pin down exactly what the
// reader sees. Little-endian ("IM") unless big_endian, then every value is byte-swapped ("MI").
class Mat5 {
 public:
  explicit Mat5(bool big_endian = false) : big_(big_endian) {}

  Mat5& Double(const std::string& name, const std::vector<int32_t>& dims,
               const std::vector<double>& re, const std::vector<double>& im = {}) {
    std::string parts = Element(9, Pack(re), 8);
    if (!im.empty()) parts += Element(9, Pack(im), 8);
    body_ += Matrix(6, im.empty() ? 0 : 0x0800, dims, name, parts);
    return *this;
  }
  Mat5& Single(const std::string& name, const std::vector<int32_t>& dims,
               const std::vector<float>& v) {
    body_ += Matrix(7, 0, dims, name, Element(7, Pack(v), 4));
    return *this;
  }
  Mat5& Char(const std::string& name, const std::string& ascii) {
    body_ += CharMatrix(name, ascii);
    return *this;
  }
  // A column cell array of char rows, as MATLAB stores InputName.
  Mat5& Cell(const std::string& name, const std::vector<std::string>& texts) {
    std::string cells;
    for (const auto& t : texts) cells += CharMatrix("", t);
    body_ += Matrix(1, 0, {static_cast<int32_t>(texts.size()), 1}, name, cells);
    return *this;
  }
  std::string Bytes() const {
    std::string header = "MATLAB 5.0 MAT-file, hand-built by frf_mat_test";
    header.resize(116, ' ');
    header += std::string(8, '\0');
    header += big_ ? std::string("\x01\x00MI", 4) : std::string("\x00\x01IM", 4);
    return header + body_;
  }

 private:
  template <class T>
  std::string Pack(const std::vector<T>& v) const {
    std::string s(v.size() * sizeof(T), '\0');
    if (!v.empty()) std::memcpy(s.data(), v.data(), s.size());
    return s;
  }
  std::string U32(uint32_t v) const {
    return Swapped(std::string(reinterpret_cast<char*>(&v), 4), 4);
  }
  std::string Swapped(std::string s, size_t unit) const {
    if (big_) {
      for (size_t i = 0; i + unit <= s.size(); i += unit)
        std::reverse(s.begin() + i, s.begin() + i + unit);
    }
    return s;
  }
  // A data element: tag, data (byte-swapped in units of `unit` bytes), padding to 8 bytes.
  std::string Element(uint32_t type, const std::string& data, size_t unit) const {
    std::string e = U32(type) + U32(static_cast<uint32_t>(data.size())) + Swapped(data, unit);
    e.resize((e.size() + 7) / 8 * 8, '\0');
    return e;
  }
  std::string Matrix(uint32_t klass, uint32_t flags, const std::vector<int32_t>& dims,
                     const std::string& name, const std::string& parts) const {
    std::string content = Element(6, U32(klass | flags) + U32(0), 1) +
                          Element(5, Swapped(Pack(dims), 4), 1) + Element(1, name, 1) + parts;
    return U32(14) + U32(static_cast<uint32_t>(content.size())) + content;
  }
  std::string CharMatrix(const std::string& name, const std::string& ascii) const {
    std::vector<uint16_t> units(ascii.begin(), ascii.end());
    const std::vector<int32_t> dims = {ascii.empty() ? 0 : 1, static_cast<int32_t>(ascii.size())};
    return Matrix(4, 0, dims, name, Element(4, Pack(units), 2));
  }

  bool big_;
  std::string body_;
};

using testing::InvalidArgumentMessage;

// Writes `bytes` to `path`, reads it and expects a refusal naming the file and every `part`.
void ExpectMatRefused(const std::string& path, const std::string& bytes,
                      std::initializer_list<const char*> parts) {
  WriteBytes(path, bytes);
  const std::string message = InvalidArgumentMessage([&] { ReadFrfMat(path); });
  EXPECT_NE(message.find(path), std::string::npos) << message;
  for (const char* part : parts) EXPECT_NE(message.find(part), std::string::npos) << message;
}

// A hand-built file that starts with `Frequency` = f (F×1); the tests add ResponseData and more.
Mat5 Siso(const std::vector<double>& f) {
  Mat5 mat;
  mat.Double("Frequency", {static_cast<int32_t>(f.size()), 1}, f);
  return mat;
}

// Copies every variable of a MAT file into a new file of the given version and compression, as
// MATLAB's `save -v7` (compressed) and `save -v7.3` store them. False if matio cannot create
// that version (v7.3 without HDF5).
bool Convert(const std::string& from, const std::string& to, mat_ft version,
             matio_compression compression) {
  mat_t* in = Mat_Open(from.c_str(), MAT_ACC_RDONLY);
  if (in == nullptr) return false;
  mat_t* out = Mat_CreateVer(to.c_str(), nullptr, version);
  if (out == nullptr) {
    Mat_Close(in);
    return false;
  }
  bool ok = true;
  while (matvar_t* v = Mat_VarReadNext(in)) {
    ok = ok && Mat_VarWrite(out, v, compression) == 0;
    Mat_VarFree(v);
  }
  Mat_Close(in);
  Mat_Close(out);
  return ok;
}

TEST(FrfMatTest, RoundTripsA2x3MatrixBitForBit) {
  MatDir dir;
  const FrfMatrix m = MatSample();
  const std::string path = dir / "m.mat";
  WriteFrfMat(m, path);
  ExpectIdentical(ReadFrfMat(path), m);
  EXPECT_EQ(dir.Entries(), 1);  // no temporary file is left behind
  // Writing over an existing file replaces it.
  FrfMatrix other = MatSample();
  other.response(0, 0, 0) = {42.0, -42.0};
  WriteFrfMat(other, path);
  EXPECT_EQ(ReadFrfMat(path).response(0, 0, 0), std::complex<double>(42.0, -42.0));
}

TEST(FrfMatTest, WritesTheSameBytesForTheSameMatrix) {
  MatDir dir;
  WriteFrfMat(MatSample(), dir / "a.mat");
  WriteFrfMat(MatSample(), dir / "b.mat");
  EXPECT_EQ(ReadFile(dir / "a.mat"), ReadFile(dir / "b.mat"));
  EXPECT_EQ(ReadFile(dir / "a.mat").substr(0, 19), "MATLAB 5.0 MAT-file");
}

TEST(FrfMatTest, ReadsMatlabColumnMajorOrder) {
  // Entry (i, j, k) of a 2×3×4 array is element i + 2j + 6k; its value names its indices.
  const int p = 2, m = 3, F = 4;
  std::vector<double> re(p * m * F), im(p * m * F);
  for (int k = 0; k < F; ++k) {
    for (int j = 0; j < m; ++j) {
      for (int i = 0; i < p; ++i) {
        re[i + p * j + p * m * k] = 100.0 * (i + 1) + 10.0 * (j + 1) + (k + 1);
        im[i + p * j + p * m * k] = -(k + 1.0);
      }
    }
  }
  MatDir dir;
  const std::string path = dir / "hand.mat";
  WriteBytes(path, Mat5()
                       .Double("Frequency", {1, F}, {1, 2, 3, 4})
                       .Double("ResponseData", {p, m, F}, re, im)
                       .Bytes());
  const FrfMatrix r = ReadFrfMat(path);
  ASSERT_EQ(r.response.num_outputs(), p);
  ASSERT_EQ(r.response.num_inputs(), m);
  EXPECT_EQ(r.response(2, 1, 0), std::complex<double>(213.0, -3.0));  // i = 1, j = 0, k = 2
  for (int k = 0; k < F; ++k) {
    for (int i = 0; i < p; ++i) {
      for (int j = 0; j < m; ++j) {
        EXPECT_EQ(r.response(k, i, j),
                  std::complex<double>(100.0 * (i + 1) + 10.0 * (j + 1) + (k + 1), -(k + 1.0)));
      }
    }
  }
}

TEST(FrfMatTest, WritesMatlabColumnMajorOrder) {
  // Read back with matio directly, not with ReadFrfMat, so that a transposition in both the
  // writer and the reader could not cancel out.
  MatDir dir;
  const FrfMatrix m = MatSample();
  const std::string path = dir / "m.mat";
  WriteFrfMat(m, path);
  mat_t* mat = Mat_Open(path.c_str(), MAT_ACC_RDONLY);
  ASSERT_NE(mat, nullptr);
  matvar_t* v = Mat_VarRead(mat, "ResponseData");
  ASSERT_NE(v, nullptr);
  ASSERT_EQ(v->rank, 3);
  EXPECT_EQ(v->dims[0], 2u);
  EXPECT_EQ(v->dims[1], 3u);
  EXPECT_EQ(v->dims[2], 6u);
  ASSERT_TRUE(v->isComplex);
  const auto* split = static_cast<const mat_complex_split_t*>(v->data);
  const auto* re = static_cast<const double*>(split->Re);
  const auto* im = static_cast<const double*>(split->Im);
  for (int k = 0; k < 6; ++k) {
    for (int i = 0; i < 2; ++i) {
      for (int j = 0; j < 3; ++j) {
        EXPECT_EQ(re[i + 2 * j + 6 * k], m.response(k, i, j).real());
        EXPECT_EQ(im[i + 2 * j + 6 * k], m.response(k, i, j).imag());
      }
    }
  }
  Mat_VarFree(v);
  matvar_t* f = Mat_VarRead(mat, "Frequency");
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->dims[0], 6u);
  EXPECT_EQ(f->dims[1], 1u);
  EXPECT_EQ(static_cast<const double*>(f->data)[2], 7.0);
  Mat_VarFree(f);
  Mat_Close(mat);
}

TEST(FrfMatTest, StoresTextAsUtf16AsMatlabDoes) {
  // "µ" is one UTF-16 unit, U+1D6FC (mathematical italic alpha) a surrogate pair.
  MatDir dir;
  FrfMatrix m = MatSample();
  m.inputs[0].unit = "µV";
  m.outputs[1].name = "\U0001D6FC1";
  WriteFrfMat(m, dir / "u.mat");
  const FrfMatrix r = ReadFrfMat(dir / "u.mat");
  EXPECT_EQ(r.inputs[0].unit, "µV");
  EXPECT_EQ(r.outputs[1].name, "\U0001D6FC1");
  EXPECT_EQ(r.response.output_names()[1], "\U0001D6FC1");
  mat_t* mat = Mat_Open((dir / "u.mat").c_str(), MAT_ACC_RDONLY);
  ASSERT_NE(mat, nullptr);
  matvar_t* names = Mat_VarRead(mat, "OutputName");
  ASSERT_NE(names, nullptr);
  const matvar_t* name = Mat_VarGetCell(names, 1);
  ASSERT_NE(name, nullptr);
  ASSERT_EQ(name->class_type, MAT_C_CHAR);
  ASSERT_EQ(name->data_type, MAT_T_UINT16);
  ASSERT_EQ(name->dims[1], 3u);
  const auto* units = static_cast<const uint16_t*>(name->data);
  EXPECT_EQ(units[0], 0xD835);
  EXPECT_EQ(units[1], 0xDEFC);
  EXPECT_EQ(units[2], u'1');
  Mat_VarFree(names);
  Mat_Close(mat);
}

TEST(FrfMatTest, ConvertsRadPerSecondAndOtherUnitsToTheGrid) {
  MatDir dir;
  const std::string path = dir / "u.mat";
  const std::vector<double> w = {1.0, lti::kTwoPi, 100.0};
  for (const char* unit : {"rad/s", "rad/TimeUnit"}) {
    WriteBytes(
        path,
        Siso(w).Double("ResponseData", {1, 1, 3}, {1, 2, 3}).Char("FrequencyUnit", unit).Bytes());
    const FrfMatrix r = ReadFrfMat(path);
    // rad/s go into the grid as they are.
    for (int k = 0; k < 3; ++k) EXPECT_EQ(r.response.grid()[k], w[k]) << unit;
    EXPECT_NEAR(r.response.grid().hz()[1], 1.0, kUnitTolerance) << unit;
    EXPECT_NEAR(r.response.grid().hz()[2], 100.0 / lti::kTwoPi, kUnitTolerance * 100) << unit;
  }
  WriteBytes(path, Siso({1.0, 2.0})
                       .Double("ResponseData", {1, 1, 2}, {1, 2})
                       .Char("FrequencyUnit", "kHz")
                       .Bytes());
  EXPECT_NEAR(ReadFrfMat(path).response.grid().hz()[1], 2000.0, 2000.0 * kUnitTolerance);
  WriteBytes(path, Siso({60.0, 120.0})
                       .Double("ResponseData", {1, 1, 2}, {1, 2})
                       .Char("FrequencyUnit", "rpm")
                       .Bytes());
  EXPECT_NEAR(ReadFrfMat(path).response.grid().hz()[1], 2.0, 2.0 * kUnitTolerance);
  // cycles/TimeUnit is Hz as long as TimeUnit is seconds.
  WriteBytes(path, Siso({3.0})
                       .Double("ResponseData", {1, 1}, {1})
                       .Char("FrequencyUnit", "cycles/TimeUnit")
                       .Char("TimeUnit", "seconds")
                       .Bytes());
  EXPECT_EQ(ReadFrfMat(path).response.grid().hz()[0], 3.0);
  ExpectMatRefused(path,
                   Siso({3.0})
                       .Double("ResponseData", {1, 1}, {1})
                       .Char("FrequencyUnit", "rad/TimeUnit")
                       .Char("TimeUnit", "milliseconds")
                       .Bytes(),
                   {"TimeUnit", "milliseconds"});
  ExpectMatRefused(
      path,
      Siso({3.0}).Double("ResponseData", {1, 1}, {1}).Char("FrequencyUnit", "furlongs").Bytes(),
      {"FrequencyUnit", "furlongs", "'Hz'"});
}

TEST(FrfMatTest, AcceptsRealDataAndTheRank2ShapesMatlabLeaves) {
  MatDir dir;
  const std::string path = dir / "s.mat";
  // 1×F and F×1 for one output and one input; real data read as zero imaginary parts.
  for (const std::vector<int32_t>& dims : {std::vector<int32_t>{1, 3}, {3, 1}, {1, 1, 3}}) {
    WriteBytes(path, Siso({1, 2, 3}).Double("ResponseData", dims, {0.5, -1.5, 2.5}).Bytes());
    const FrfMatrix r = ReadFrfMat(path);
    ASSERT_EQ(r.response.num_outputs(), 1);
    ASSERT_EQ(r.response.num_inputs(), 1);
    EXPECT_EQ(r.response(1, 0, 0), std::complex<double>(-1.5, 0.0));
    EXPECT_EQ(r.response(2, 0, 0), std::complex<double>(2.5, 0.0));
  }
  // p×m at a single frequency (MATLAB drops the trailing singleton dimension).
  WriteBytes(path, Siso({5}).Double("ResponseData", {2, 3}, {1, 2, 3, 4, 5, 6}).Bytes());
  const FrfMatrix r = ReadFrfMat(path);
  ASSERT_EQ(r.response.num_outputs(), 2);
  ASSERT_EQ(r.response.num_inputs(), 3);
  EXPECT_EQ(r.response(0, 1, 2), std::complex<double>(6.0, 0.0));
  EXPECT_EQ(r.response(0, 0, 1), std::complex<double>(3.0, 0.0));
}

TEST(FrfMatTest, UsesDefaultsForAbsentOptionalVariables) {
  MatDir dir;
  const std::string path = dir / "d.mat";
  WriteBytes(path, Mat5()
                       .Double("Frequency", {2, 1}, {10, 20})
                       .Double("ResponseData", {2, 1, 2}, {1, 2, 3, 4}, {0, 0, 0, 1})
                       .Cell("OutputName", {"", "acc"})
                       .Double("unrelated", {1, 1}, {7})
                       .Bytes());
  const FrfMatrix r = ReadFrfMat(path);
  EXPECT_EQ(r.function, FunctionType::kFrf);
  ASSERT_EQ(r.outputs.size(), 2u);
  EXPECT_EQ(r.outputs[0].name, "y1");  // empty in the file, as MATLAB leaves unnamed channels
  EXPECT_EQ(r.outputs[1].name, "acc");
  EXPECT_EQ(r.inputs[0].name, "u1");
  EXPECT_EQ(r.inputs[0].node, 0);
  EXPECT_EQ(r.inputs[0].unit, "");
  EXPECT_EQ(r.response.output_names(), (std::vector<std::string>{"y1", "acc"}));
  EXPECT_EQ(r.response.grid().hz()[1], 20.0);
  EXPECT_EQ(r.response(1, 1, 0), std::complex<double>(4.0, 1.0));
}

TEST(FrfMatTest, ReadsBigEndianFiles) {
  MatDir dir;
  const std::string path = dir / "be.mat";
  WriteBytes(path, Mat5(true)
                       .Double("Frequency", {2, 1}, {10, 20.5})
                       .Double("ResponseData", {1, 2, 2}, {1, 2, 3, 4}, {-1, -2, -3, -4})
                       .Cell("InputName", {"a", "bc"})
                       .Bytes());
  const FrfMatrix r = ReadFrfMat(path);
  EXPECT_EQ(r.response.grid().hz()[1], 20.5);
  EXPECT_EQ(r.response(1, 0, 1), std::complex<double>(4.0, -4.0));
  EXPECT_EQ(r.inputs[1].name, "bc");
}

TEST(FrfMatTest, RefusesMissingVariablesAndWrongClasses) {
  MatDir dir;
  const std::string path = dir / "e.mat";
  ExpectMatRefused(path, Mat5().Double("ResponseData", {1, 1, 1}, {1}).Bytes(),
                   {"'Frequency'", "missing"});
  ExpectMatRefused(path, Mat5().Double("Frequency", {1, 1}, {1}).Bytes(),
                   {"'ResponseData'", "missing"});
  ExpectMatRefused(
      path,
      Mat5().Single("Frequency", {2, 1}, {1, 2}).Double("ResponseData", {1, 2}, {1, 2}).Bytes(),
      {"Frequency", "double", "single 2×1"});
  ExpectMatRefused(path, Siso({1, 2}).Single("ResponseData", {1, 2}, {1, 2}).Bytes(),
                   {"ResponseData", "double", "single 1×2"});
  ExpectMatRefused(path,
                   Mat5()
                       .Double("Frequency", {2, 1}, {1, 2}, {0, 1})
                       .Double("ResponseData", {1, 2}, {1, 2})
                       .Bytes(),
                   {"Frequency", "real", "complex double 2×1"});
  ExpectMatRefused(
      path,
      Siso({1, 2}).Double("ResponseData", {1, 2}, {1, 2}).Double("InputName", {1, 1}, {3}).Bytes(),
      {"InputName", "cell array of char", "double 1×1"});
  ExpectMatRefused(path,
                   Siso({1, 2})
                       .Double("ResponseData", {1, 2}, {1, 2})
                       .Double("FunctionType", {1, 1}, {3})
                       .Bytes(),
                   {"FunctionType", "char"});
}

TEST(FrfMatTest, RefusesShapeMismatchesNamingBothShapes) {
  MatDir dir;
  const std::string path = dir / "e.mat";
  ExpectMatRefused(
      path,
      Siso({1, 2, 3, 4}).Double("ResponseData", {2, 3, 5}, std::vector<double>(30, 1.0)).Bytes(),
      {"ResponseData", "p×m×4", "2×3×5"});
  ExpectMatRefused(
      path, Siso({1, 2, 3}).Double("ResponseData", {2, 3}, std::vector<double>(6, 1.0)).Bytes(),
      {"ResponseData", "1×3", "got 2×3"});
  ExpectMatRefused(path, Siso({1, 2}).Double("ResponseData", {1, 1, 1, 2}, {1, 2}).Bytes(),
                   {"ResponseData", "1×1×1×2"});
  ExpectMatRefused(path,
                   Mat5()
                       .Double("Frequency", {2, 2}, {1, 2, 3, 4})
                       .Double("ResponseData", {1, 4}, {1, 2, 3, 4})
                       .Bytes(),
                   {"Frequency", "vector", "2×2"});
  ExpectMatRefused(
      path,
      Siso({1, 2}).Double("ResponseData", {1, 2}, {1, 2}).Cell("InputName", {"a", "b"}).Bytes(),
      {"InputName", "1 element", "got 2"});
  ExpectMatRefused(path,
                   Siso({1})
                       .Double("ResponseData", {2, 3}, std::vector<double>(6, 1.0))
                       .Cell("OutputUnit", {"V"})
                       .Bytes(),
                   {"OutputUnit", "2 elements", "got 1"});
  ExpectMatRefused(path,
                   Siso({1})
                       .Double("ResponseData", {2, 3}, std::vector<double>(6, 1.0))
                       .Double("InputNode", {1, 2}, {1, 2})
                       .Bytes(),
                   {"InputNode", "3 elements", "got 2"});
}

TEST(FrfMatTest, RefusesBadFrequenciesAndValues) {
  MatDir dir;
  const std::string path = dir / "e.mat";
  const double nan = std::nan(""), inf = HUGE_VAL;
  ExpectMatRefused(path, Siso({1, 3, 2}).Double("ResponseData", {1, 3}, {1, 2, 3}).Bytes(),
                   {"Frequency", "strictly increasing", "Frequency(3) = 2 follows 3"});
  ExpectMatRefused(path, Siso({1, 1}).Double("ResponseData", {1, 2}, {1, 2}).Bytes(),
                   {"strictly increasing"});
  ExpectMatRefused(path, Siso({-1, 1}).Double("ResponseData", {1, 2}, {1, 2}).Bytes(),
                   {"Frequency(1)", ">= 0"});
  ExpectMatRefused(path, Siso({1, nan}).Double("ResponseData", {1, 2}, {1, 2}).Bytes(),
                   {"Frequency(2)", "finite"});
  ExpectMatRefused(path, Siso({}).Double("ResponseData", {1, 0}, {}).Bytes(),
                   {"Frequency", "at least one"});
  ExpectMatRefused(path,
                   Siso({1, 2, 3})
                       .Double("ResponseData", {2, 1, 3}, {1, 2, 3, 4, 5, 6}, {0, 0, 0, 0, 0, inf})
                       .Bytes(),
                   {"ResponseData(2,1,3)", "finite"});
  ExpectMatRefused(
      path,
      Siso({1}).Double("ResponseData", {1, 1}, {1}).Double("InputNode", {1, 1}, {1.5}).Bytes(),
      {"InputNode(1)", "integer", "1.5"});
  ExpectMatRefused(
      path,
      Siso({1}).Double("ResponseData", {1, 1}, {1}).Double("OutputDirection", {1, 1}, {9}).Bytes(),
      {"OutputDirection(1)", "[-6, 6]"});
  ExpectMatRefused(
      path, Siso({1}).Double("ResponseData", {1, 1}, {1}).Char("FunctionType", "bode").Bytes(),
      {"FunctionType", "bode", "\"frf\""});
}

TEST(FrfMatTest, RefusesFilesThatAreNotMatV5OrV73) {
  MatDir dir;
  EXPECT_NE(
      InvalidArgumentMessage([&] { ReadFrfMat(dir / "missing.mat"); }).find(dir / "missing.mat"),
      std::string::npos);
  const std::string path = dir / "x.mat";
  ExpectMatRefused(path, "", {"128-byte header"});
  ExpectMatRefused(path, std::string(200, 'a'), {"endian", "MAT v4"});
  std::string bytes = Siso({1}).Double("ResponseData", {1, 1}, {1}).Bytes();
  bytes[124] = 7;
  ExpectMatRefused(path, bytes, {"version"});
  bytes = Siso({1}).Double("ResponseData", {1, 1}, {1}).Bytes();
  bytes[125] = 2;  // v7.3 header without HDF5 data
  ExpectMatRefused(path, bytes, {"v7.3", "HDF5"});
  bytes = Siso({1}).Double("ResponseData", {1, 1}, {1}).Bytes();
  ExpectMatRefused(path, bytes.substr(0, bytes.size() - 8), {"truncated"});
  // A dimension claiming more elements than the file holds is refused before matio allocates.
  bytes = Siso({1}).Double("ResponseData", {1, 1}, {1}).Bytes();
  const size_t dims = bytes.find(std::string("\x05\x00\x00\x00\x08\x00\x00\x00", 8), 128 + 8);
  ASSERT_NE(dims, std::string::npos);
  bytes[dims + 8 + 3] = 0x7F;
  ExpectMatRefused(path, bytes, {"dimensions"});
}

TEST(FrfMatTest, ReadsCompressedAndV73Files) {
  MatDir dir;
  const FrfMatrix m = MatSample();
  WriteFrfMat(m, dir / "v5.mat");
  ASSERT_TRUE(Convert(dir / "v5.mat", dir / "v7.mat", MAT_FT_MAT5, MAT_COMPRESSION_ZLIB));
  ExpectIdentical(ReadFrfMat(dir / "v7.mat"), m);
  EXPECT_NE(DescribeFrfMat(dir / "v7.mat").find("(compressed)"), std::string::npos);
  if (!Convert(dir / "v5.mat", dir / "v73.mat", MAT_FT_MAT73, MAT_COMPRESSION_NONE)) {
    GTEST_SKIP() << "this matio cannot write MAT v7.3 (built without HDF5); v7.3 not tested";
  }
  ExpectIdentical(ReadFrfMat(dir / "v73.mat"), m);
  EXPECT_NE(DescribeFrfMat(dir / "v73.mat").find("MAT v7.3"), std::string::npos);
}

// Replaces the variable `name` of the v7.3 file at `path` by a dataset of one element of
// `element_bytes` bytes (a fixed-length string) that has no data in the file: HDF5 would allocate
// the element for the read's conversion buffer. False if HDF5 refuses to make it.
bool ReplaceByHugeElement(const std::string& path, const char* name, size_t element_bytes) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (file < 0) return false;
  bool ok = H5Ldelete(file, name, H5P_DEFAULT) >= 0;
  const hid_t type = H5Tcopy(H5T_C_S1);
  ok = ok && H5Tset_size(type, element_bytes) >= 0;
  const hsize_t one = 1;
  const hid_t space = H5Screate_simple(1, &one, nullptr);
  const hid_t set =
      ok ? H5Dcreate2(file, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT) : -1;
  ok = ok && set >= 0;
  if (set >= 0) H5Dclose(set);
  H5Sclose(space);
  H5Tclose(type);
  H5Fclose(file);
  return ok;
}

// A corrupted datatype in a v7.3 file (found by fuzzing: an element of 4 GiB in a cell of
// channel names) is refused before matio reads it, naming the dataset.
TEST(FrfMatTest, RefusesV73DatasetsWhoseElementsCannotBeInTheFile) {
  MatDir dir;
  WriteFrfMat(MatSample(), dir / "v5.mat");
  if (!Convert(dir / "v5.mat", dir / "v73.mat", MAT_FT_MAT73, MAT_COMPRESSION_NONE)) {
    GTEST_SKIP() << "this matio cannot write MAT v7.3 (built without HDF5); v7.3 not tested";
  }
  ASSERT_TRUE(ReplaceByHugeElement(dir / "v73.mat", "InputName", size_t{1} << 30));
  for (const auto& read : std::vector<std::function<void()>>{
           [&] { ReadFrfMat(dir / "v73.mat"); }, [&] { DescribeFrfMat(dir / "v73.mat"); }}) {
    const std::string message = InvalidArgumentMessage(read);
    for (const char* part : {"HDF5", "corrupted", "InputName", "1073741824 bytes"}) {
      EXPECT_NE(message.find(part), std::string::npos) << part << "\n" << message;
    }
    EXPECT_NE(message.find(dir / "v73.mat"), std::string::npos) << message;
  }
}

TEST(FrfMatTest, DescribesVariablesAndWhatWasUnderstood) {
  MatDir dir;
  const std::string path = dir / "m.mat";
  WriteFrfMat(MatSample(), path);
  const std::string info = DescribeFrfMat(path);
  for (const char* part : {"MAT v5", "12 variables", "ResponseData", "complex double 2×3×6",
                           "Frequency", "double 6×1", "InputName", "cell 3×1",
                           "understood as: transmissibility FRF matrix, 2 outputs × 3 inputs at 6 "
                           "frequencies from 0.5 Hz to 1234.5678 Hz",
                           "output 2: w_tip (node 102, direction -3, unit 'm')",
                           "input 3: F (node 7, direction 1, unit 'N')"}) {
    EXPECT_NE(info.find(part), std::string::npos) << part << "\n" << info;
  }
  WriteBytes(path,
             Siso({1, 2}).Double("ResponseData", {2, 3, 5}, std::vector<double>(30, 0.0)).Bytes());
  const std::string refused = DescribeFrfMat(path);
  EXPECT_NE(refused.find("not readable as an FRF matrix"), std::string::npos) << refused;
  EXPECT_NE(refused.find("2×3×5"), std::string::npos) << refused;
  WriteBytes(path, "not a mat file");
  EXPECT_NE(InvalidArgumentMessage([&] { DescribeFrfMat(path); }).find(path), std::string::npos);
}

TEST(FrfMatTest, WriteRefusesInvalidMatricesAndPathsAndLeavesNoTemporary) {
  MatDir dir;
  FrfMatrix bad = MatSample();
  bad.inputs.pop_back();
  std::string message = InvalidArgumentMessage([&] { WriteFrfMat(bad, dir / "bad.mat"); });
  EXPECT_NE(message.find(dir / "bad.mat"), std::string::npos) << message;
  bad = MatSample();
  bad.response(2, 1, 1) = {std::nan(""), 0.0};
  EXPECT_NE(InvalidArgumentMessage([&] { WriteFrfMat(bad, dir / "bad.mat"); }).find("not finite"),
            std::string::npos);
  const std::string missing = dir / "no/such/folder.mat";
  message = InvalidArgumentMessage([&] { WriteFrfMat(MatSample(), missing); });
  EXPECT_NE(message.find(missing), std::string::npos) << message;
  fs::create_directories(dir / "in_the_way");
  message = InvalidArgumentMessage([&] { WriteFrfMat(MatSample(), dir / "in_the_way"); });
  EXPECT_NE(message.find(dir / "in_the_way"), std::string::npos) << message;
  EXPECT_TRUE(fs::is_directory(dir / "in_the_way"));
  EXPECT_EQ(dir.Entries(), 1);  // only the folder: no temporary files
}

// Each corrupted file parses (to a valid matrix) or is refused with a message naming the file;
// none may crash, hang or leak (the ASan build checks the last two).
struct FuzzOutcome {
  int parsed = 0;
  int refused = 0;
};

void ReadCorrupted(const std::string& path, const std::string& bytes, const std::string& label,
                   FuzzOutcome& outcome) {
  WriteBytes(path, bytes);
  try {
    const FrfMatrix m = ReadFrfMat(path);
    EXPECT_NO_THROW(m.Validate()) << label;
    ++outcome.parsed;
  } catch (const std::invalid_argument& e) {
    ++outcome.refused;
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << label << ": " << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << label << ": not std::invalid_argument: " << e.what();
  }
  try {
    EXPECT_FALSE(DescribeFrfMat(path).empty()) << label;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << label << ": " << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << label << ": not std::invalid_argument: " << e.what();
  }
}

void Fuzz(const std::string& original, const std::string& path, unsigned seed,
          FuzzOutcome& truncated, FuzzOutcome& flipped) {
  std::mt19937 rng(seed);
  // Truncations at about 100 positions spread over the whole file.
  for (int t = 0; t < 100; ++t) {
    const size_t at = original.size() * static_cast<size_t>(t) / 100 + rng() % 7;
    ReadCorrupted(path, original.substr(0, std::min(at, original.size() - 1)),
                  fmt::format("truncated at {}", at), truncated);
  }
  // 200 files with one byte changed, and 50 with four.
  for (int t = 0; t < 250; ++t) {
    std::string bytes = original;
    std::string label = "flipped";
    for (int b = 0; b < (t < 200 ? 1 : 4); ++b) {
      const size_t at = rng() % bytes.size();
      const auto mask = static_cast<char>(1 + rng() % 255);
      bytes[at] = static_cast<char>(bytes[at] ^ mask);
      label += fmt::format(" byte {} by 0x{:02x}", at, static_cast<unsigned char>(mask));
    }
    ReadCorrupted(path, bytes, label, flipped);
  }
}

TEST(FrfMatTest, SurvivesTruncatedAndCorruptedFiles) {
  MatDir dir;
  WriteFrfMat(MatSample(), dir / "m.mat");
  const std::string original = ReadFile(dir / "m.mat");
  FuzzOutcome truncated, flipped;
  Fuzz(original, dir / "fuzz.mat", 20240611u, truncated, flipped);
  // A cut inside any variable is refused; only a cut exactly between two variables can parse
  // (the later, optional ones then missing), and 12 boundaries allow at most a few such cuts.
  // Flips inside the values give other valid values and parse.
  EXPECT_GE(truncated.refused, 88) << truncated.parsed << " parsed";
  EXPECT_GT(flipped.refused, 0);
  EXPECT_GT(flipped.parsed, 0);
}

TEST(FrfMatTest, SurvivesTruncatedAndCorruptedCompressedFiles) {
  MatDir dir;
  WriteFrfMat(MatSample(), dir / "m.mat");
  ASSERT_TRUE(Convert(dir / "m.mat", dir / "z.mat", MAT_FT_MAT5, MAT_COMPRESSION_ZLIB));
  const std::string original = ReadFile(dir / "z.mat");
  FuzzOutcome truncated, flipped;
  Fuzz(original, dir / "fuzz.mat", 7u, truncated, flipped);
  // zlib's checksum catches nearly every flip, and a cut stream cannot be decompressed.
  EXPECT_GE(truncated.refused, 88) << truncated.parsed << " parsed";
  EXPECT_GT(flipped.refused, flipped.parsed);
}

// scipy.io.loadmat is an independent reader of MAT v5: it must see the same shape, order and
// values. tests/io/read_frf_mat.py prints them; Debian's python3-scipy provides scipy.
TEST(FrfMatTest, ScipyReadsTheWrittenFile) {
  // The python3 on PATH may be another installation (pyenv, a venv) than Debian's, which
  // python3-scipy extends; take the first that has scipy.
  std::string python;
  for (const char* candidate : {"python3", "/usr/bin/python3"}) {
    const std::string probe = fmt::format("{} -c 'import scipy.io' > /dev/null 2>&1", candidate);
    if (std::system(probe.c_str()) == 0) {
      python = candidate;
      break;
    }
  }
  if (python.empty()) {
    GTEST_SKIP() << "python3 with scipy is not installed (Debian: python3-scipy); the check of "
                    "WriteFrfMat's output by an independent reader is skipped";
  }
  MatDir dir;
  const FrfMatrix m = MatSample();
  WriteFrfMat(m, dir / "m.mat");
  const std::string command = fmt::format("{} '{}/tests/io/read_frf_mat.py' '{}' > '{}'", python,
                                          METABEAM_SOURCE_DIR, dir / "m.mat", dir / "out.txt");
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  std::istringstream out(ReadFile(dir / "out.txt"));
  std::string key;
  int p = 0, nm = 0, F = 0;
  double f_sum = 0, re_sum = 0, im_sum = 0;
  std::string inputs, outputs, function, units;
  out >> key >> p >> nm >> F;
  EXPECT_EQ(key, "shape");
  out >> key >> f_sum >> key >> re_sum >> key >> im_sum;
  out >> key >> inputs >> key >> outputs >> key >> units >> key >> function;
  EXPECT_EQ(p, 2);
  EXPECT_EQ(nm, 3);
  EXPECT_EQ(F, 6);
  // The same weighted sums here: weights 1 + i + 10 j + 100 k tell any transposition apart.
  double want_f = 0, want_re = 0, want_im = 0, scale_re = 0, scale_im = 0;
  for (int k = 0; k < 6; ++k) {
    want_f += m.response.grid().hz()[k];
    for (int i = 0; i < 2; ++i) {
      for (int j = 0; j < 3; ++j) {
        const double w = 1.0 + i + 10.0 * j + 100.0 * k;
        want_re += w * m.response(k, i, j).real();
        want_im += w * m.response(k, i, j).imag();
        scale_re += std::abs(w * m.response(k, i, j).real());
        scale_im += std::abs(w * m.response(k, i, j).imag());
      }
    }
  }
  EXPECT_NEAR(f_sum, want_f, kChecksumTolerance * want_f);
  EXPECT_NEAR(re_sum, want_re, kChecksumTolerance * scale_re);
  EXPECT_NEAR(im_sum, want_im, kChecksumTolerance * scale_im);
  EXPECT_EQ(inputs, "Va1,Va2,F");
  EXPECT_EQ(outputs, "Vs1,w_tip");
  EXPECT_EQ(units, "V,m|V,V,N");
  EXPECT_EQ(function, "transmissibility");
}

}  // namespace
}  // namespace metabeam::io
