#include "metabeam/io/uff58.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <stdexcept>

#include "testing/errors.h"

namespace metabeam::io {
namespace {

// E13.5 keeps 6 significant digits: rounding moves a value by at most 5e-6 of itself.
constexpr double kSingleDigits = 5e-6;
// E20.12 keeps 13 significant digits: rounding moves a value by at most 5e-13 of itself.
constexpr double kDoubleDigits = 5e-13;
// A float holds a 6-digit decimal to 2^-24 of itself; ASCII and binary copies of one float
// record agree to the sum of both roundings.
constexpr double kAsciiVsBinary = kSingleDigits + 6e-8;
// FrequencyGrid stores 2π·f, so grid().hz() returns f to a few ulps.
constexpr double kGridUlps = 1e-14;

std::string DataPath(const std::string& name) {
  return std::string(METABEAM_SOURCE_DIR) + "/tests/data/uff/" + name;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

using testing::InvalidArgumentMessage;

bool UffContains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

void ExpectNear(double got, double want, double relative, const std::string& what) {
  EXPECT_LE(std::abs(got - want), relative * std::abs(want))
      << what << ": " << got << " vs " << want;
}

// A record of every kind the writer knows, with 7 points so that the last line is partial, and
// values that need 3-digit exponents (which make E13.5 fields touch).
Uff58Record MakeRecord(int ordinate_type, bool even) {
  Uff58Record r;
  r.id1 = "Accelerance 101:+Z / 1:+Z";
  r.id2 = "rig B";
  r.id3 = "01-Jan-24 12:00:00";
  r.id4 = "Vs1";
  r.id5 = "Va1";
  r.function_type = 4;
  r.function_id = 12;
  r.version = 3;
  r.load_case = 0;
  r.response_entity = "BEAM";
  r.response_node = 101;
  r.response_direction = -3;
  r.reference_entity = "SHAKER";
  r.reference_node = 1;
  r.reference_direction = 3;
  r.ordinate_type = ordinate_type;
  r.even = even;
  r.x_min = even ? 0.5 : 0.0;
  r.dx = even ? 0.25 : 0.0;
  r.z_axis = 1500.0;
  r.abscissa = {18, 0, 0, 0, "Frequency", "Hz"};
  r.ordinate = {12, 1, 0, 0, "Acceleration", "m/s^2"};
  r.denominator = {13, 0, 1, 0, "Force", "N"};
  r.z = {19, 0, 0, 0, "RPM", "rpm"};
  const double values[] = {
      -1.0 / 3.0,     2.718281828459045, -1.2345678901234e-120, 6.02214076e23, 0.0,
      -9.87654321e-5, 1.0 / 7.0};
  for (int k = 0; k < 7; ++k) {
    r.x.push_back(even ? r.x_min + k * r.dx : 0.1 * (k + 1) * (k + 1));
    const double im = ordinate_type == 5 || ordinate_type == 6 ? -values[6 - k] : 0.0;
    r.y.emplace_back(values[k], im);
  }
  return r;
}

void ExpectHeaderEq(const Uff58Record& got, const Uff58Record& want) {
  EXPECT_EQ(got.id1, want.id1);
  EXPECT_EQ(got.id2, want.id2);
  EXPECT_EQ(got.id3, want.id3);
  EXPECT_EQ(got.id4, want.id4);
  EXPECT_EQ(got.id5, want.id5);
  EXPECT_EQ(got.function_type, want.function_type);
  EXPECT_EQ(got.function_id, want.function_id);
  EXPECT_EQ(got.version, want.version);
  EXPECT_EQ(got.load_case, want.load_case);
  EXPECT_EQ(got.response_entity, want.response_entity);
  EXPECT_EQ(got.response_node, want.response_node);
  EXPECT_EQ(got.response_direction, want.response_direction);
  EXPECT_EQ(got.reference_entity, want.reference_entity);
  EXPECT_EQ(got.reference_node, want.reference_node);
  EXPECT_EQ(got.reference_direction, want.reference_direction);
  EXPECT_EQ(got.ordinate_type, want.ordinate_type);
  EXPECT_EQ(got.even, want.even);
  EXPECT_EQ(got.x_min, want.x_min);
  EXPECT_EQ(got.dx, want.dx);
  EXPECT_EQ(got.z_axis, want.z_axis);
  const Uff58Record::Axis* a[] = {&got.abscissa, &got.ordinate, &got.denominator, &got.z};
  const Uff58Record::Axis* b[] = {&want.abscissa, &want.ordinate, &want.denominator, &want.z};
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(a[k]->type, b[k]->type) << "axis " << k;
    EXPECT_EQ(a[k]->length_exp, b[k]->length_exp) << "axis " << k;
    EXPECT_EQ(a[k]->force_exp, b[k]->force_exp) << "axis " << k;
    EXPECT_EQ(a[k]->temp_exp, b[k]->temp_exp) << "axis " << k;
    EXPECT_EQ(a[k]->label, b[k]->label) << "axis " << k;
    EXPECT_EQ(a[k]->unit, b[k]->unit) << "axis " << k;
  }
}

// A 58b dataset made from the ASCII header FormatUff58 writes and the values packed by hand, in
// either byte order; `stray` goes between the data and the closing -1.
std::string MakeBinary(const Uff58Record& r, bool big_endian, const std::string& stray = "") {
  std::istringstream text(FormatUff58({r}));
  std::string line, header;
  for (int k = 0; k < 13 && std::getline(text, line); ++k) {
    if (k >= 2) header += line + "\r\n";
  }
  std::vector<double> values;
  for (size_t k = 0; k < r.y.size(); ++k) {
    if (!r.even) values.push_back(r.x[k]);
    values.push_back(r.y[k].real());
    if (r.complex()) values.push_back(r.y[k].imag());
  }
  std::string payload;
  for (double v : values) {
    unsigned char bytes[8];
    size_t n = 8;
    if (r.double_precision()) {
      std::memcpy(bytes, &v, 8);
    } else {
      const float f = static_cast<float>(v);
      std::memcpy(bytes, &f, 4);
      n = 4;
    }
    // The test host is little endian (checked in the test); big endian reverses each value.
    if (big_endian) std::reverse(bytes, bytes + n);
    payload.append(reinterpret_cast<const char*>(bytes), n);
  }
  return fmt::format("    -1\r\n    58b{:6d}{:6d}{:12d}{:12d}{:6d}{:6d}{:12d}{:12d}\r\n",
                     big_endian ? 2 : 1, 2, 11, payload.size(), 0, 0, 0, 0) +
         header + payload + stray + "    -1\r\n";
}

// A 2×2 FRF matrix with distinct DOFs and units, on the given grid in Hz.
FrfMatrix TwoByTwo(const Eigen::VectorXd& f_hz) {
  FrfMatrix m;
  m.response = lti::FrequencyResponse(lti::FrequencyGrid::FromHz(f_hz), 2, 2, {"Va1", "Va2"},
                                      {"Vs1", "w_tip"});
  m.outputs = {{"Vs1", 101, 3, "V"}, {"w_tip", 102, 3, "m"}};
  m.inputs = {{"Va1", 1, 0, "V"}, {"Va2", 2, 0, "V"}};
  for (int k = 0; k < f_hz.size(); ++k) {
    for (int i = 0; i < 2; ++i) {
      for (int j = 0; j < 2; ++j) {
        m.response(k, i, j) = {std::cos(0.3 * k + i) / (1.0 + i + 2 * j),
                               -std::sin(0.7 * k - j) * 1e-3 * (k + 1)};
      }
    }
  }
  return m;
}

TEST(Uff58Test, ReadsTheAsciiSampleTimeResponse) {
  const Uff58File f = ReadUff58(DataPath("Sample_UFF58_ascii.uff"));
  ASSERT_EQ(f.records.size(), 1u);
  EXPECT_TRUE(f.notes.empty());
  const Uff58Record& r = f.records[0];
  // Header values as printed in lines 2-13 of Sample_UFF58_ascii.uff.
  EXPECT_EQ(r.line, 2);
  EXPECT_FALSE(r.binary);
  EXPECT_EQ(r.id1, "Mic 01.0Scalar");
  EXPECT_EQ(r.id2, "NONE");
  EXPECT_EQ(r.id3, "18-Apr-16 13:49:58");
  EXPECT_EQ(r.function_type, 1);
  EXPECT_EQ(r.response_entity, "Mic 01");
  EXPECT_EQ(r.response_node, 0);
  EXPECT_EQ(r.response_direction, 1);
  EXPECT_EQ(r.reference_entity, "NONE");
  EXPECT_EQ(r.ordinate_type, 2);
  EXPECT_FALSE(r.complex());
  EXPECT_FALSE(r.double_precision());
  EXPECT_TRUE(r.even);
  EXPECT_EQ(r.x_min, 0.0);
  EXPECT_EQ(r.dx, 1.52588E-05);
  EXPECT_EQ(r.abscissa.type, 17);
  EXPECT_EQ(r.abscissa.label, "time");
  EXPECT_EQ(r.abscissa.unit, "s");
  EXPECT_EQ(r.ordinate.type, 21);
  EXPECT_EQ(r.ordinate.label, "Pressure");
  EXPECT_EQ(r.ordinate.unit, "Pa");
  EXPECT_EQ(r.denominator.unit, "NONE");
  // Data: first two values from line 14, last two from line 13229 of the file; the decimal
  // strings read to the same doubles as the literals.
  ASSERT_EQ(r.y.size(), 79292u);
  ASSERT_EQ(r.x.size(), 79292u);
  EXPECT_EQ(r.y[0], std::complex<double>(-1.47553E-02, 0.0));
  EXPECT_EQ(r.y[1].real(), -1.72957E-02);
  EXPECT_EQ(r.y[79290].real(), 4.43632E-04);
  EXPECT_EQ(r.y[79291].real(), -4.31469E-03);
  EXPECT_EQ(r.x[0], 0.0);
  EXPECT_EQ(r.x[79291], 79291 * 1.52588E-05);
}

TEST(Uff58Test, BinarySampleAgreesWithTheAsciiSampleToSinglePrecision) {
  const Uff58File a = ReadUff58(DataPath("Sample_UFF58_ascii.uff"));
  const Uff58File b = ReadUff58(DataPath("Sample_UFF58b_bin.uff"));
  ASSERT_EQ(b.records.size(), 1u);
  EXPECT_TRUE(b.notes.empty());
  const Uff58Record& rb = b.records[0];
  const Uff58Record& ra = a.records[0];
  EXPECT_TRUE(rb.binary);
  EXPECT_EQ(rb.line, 2);
  ExpectHeaderEq(rb, ra);
  ASSERT_EQ(rb.y.size(), ra.y.size());
  // The first stored float, -0.01475526f, printed as -1.47553E-02 in the ASCII file.
  EXPECT_EQ(rb.y[0].real(), static_cast<double>(-0.01475526f));
  size_t checked = 0;
  for (size_t k = 0; k < ra.y.size(); ++k) {
    if (std::abs(rb.y[k].real() - ra.y[k].real()) > kAsciiVsBinary * std::abs(ra.y[k].real())) {
      ADD_FAILURE() << "point " << k << ": binary " << rb.y[k].real() << ", ASCII "
                    << ra.y[k].real();
      break;
    }
    EXPECT_EQ(rb.y[k].imag(), 0.0);
    EXPECT_EQ(rb.x[k], ra.x[k]);
    ++checked;
  }
  EXPECT_EQ(checked, 79292u);
}

TEST(Uff58Test, ReadsThePsdSampleWithUnevenAbscissaAndLatin1Unit) {
  const Uff58File f = ReadUff58(DataPath("sample_dataset58_psd.uff"));
  ASSERT_EQ(f.records.size(), 1u);
  const Uff58Record& r = f.records[0];
  // Values as printed in sample_dataset58_psd.uff: header lines 3-13, data lines 14 and 1614.
  EXPECT_EQ(r.id1, "Power Spectral Density (PSD)");
  EXPECT_EQ(r.id2, "VibControl Random");
  EXPECT_EQ(r.id4, "Channel 1");
  EXPECT_EQ(r.function_type, 9);
  EXPECT_EQ(r.response_entity, "Pilot 1");
  EXPECT_EQ(r.ordinate_type, 5);
  EXPECT_TRUE(r.complex());
  EXPECT_FALSE(r.even);
  EXPECT_EQ(r.abscissa.unit, "Hz");
  EXPECT_EQ(r.ordinate.unit, "g\xB2/Hz");  // Latin-1 superscript two, bytes kept
  EXPECT_EQ(r.ordinate.label, "g\xB2/Hz");
  ASSERT_EQ(r.y.size(), 3201u);
  EXPECT_EQ(r.x[0], 0.0);
  EXPECT_EQ(r.x[1], 1.0);
  EXPECT_EQ(r.x[3200], 3200.0);
  EXPECT_EQ(r.y[1], std::complex<double>(1.255863E-06, 0.0));
  EXPECT_EQ(r.y[3], std::complex<double>(3.803099E-06, 0.0));
  EXPECT_EQ(r.y[3200], std::complex<double>(2.634827E-10, 0.0));

  const FrfMatrix m = AssembleFrfMatrix(f.records, "psd.uff");
  EXPECT_EQ(m.function, FunctionType::kPsd);
  ASSERT_EQ(m.response.num_frequencies(), 3201);
  EXPECT_NEAR(m.response.grid().hz()(3200), 3200.0, 3200.0 * kGridUlps);
  ASSERT_EQ(m.outputs.size(), 1u);
  EXPECT_EQ(m.outputs[0].name, "Channel 1");  // id4 names the response
  EXPECT_EQ(m.outputs[0].unit, "g\xB2/Hz");
  EXPECT_EQ(m.inputs[0].name, "0:S");  // neither id5 nor the reference entity names it
  EXPECT_EQ(m.response(3200, 0, 0), std::complex<double>(2.634827E-10, 0.0));

  const std::string info = DescribeUff58(f);
  EXPECT_TRUE(UffContains(info, "power spectral density (type 9)")) << info;
  EXPECT_TRUE(UffContains(info, "3201 points; uneven, x 0…3200 Hz; complex single")) << info;
  EXPECT_TRUE(UffContains(info, "ordinate g\\xB2/Hz")) << info;
}

TEST(Uff58Test, CrlfLineEndsAndAByteOrderMarkReadAsPlainLf) {
  const std::string lf = ReadBytes(DataPath("sample_dataset58_psd.uff"));
  std::string crlf;
  for (char c : lf) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  const Uff58File a = ParseUff58(lf, "lf.uff"), b = ParseUff58(crlf, "crlf.uff");
  ASSERT_EQ(b.records.size(), 1u);
  ExpectHeaderEq(b.records[0], a.records[0]);
  EXPECT_EQ(b.records[0].x, a.records[0].x);
  EXPECT_EQ(b.records[0].y, a.records[0].y);
  // A UTF-8 byte-order mark before the first -1 is passed over.
  const Uff58File c = ParseUff58("\xEF\xBB\xBF" + crlf, "bom.uff");
  ASSERT_EQ(c.records.size(), 1u);
  EXPECT_EQ(c.records[0].y, a.records[0].y);
}

TEST(Uff58Test, TimeResponseSampleAssemblesWithTheTimesAsAbscissa) {
  const FrfMatrix m =
      AssembleFrfMatrix(ReadUff58(DataPath("Sample_UFF58_ascii.uff")).records, "ascii.uff");
  EXPECT_EQ(m.function, FunctionType::kTimeResponse);
  ASSERT_EQ(m.response.num_frequencies(), 79292);
  EXPECT_NEAR(m.response.grid().hz()(79291), 79291 * 1.52588E-05, kGridUlps * 79291 * 1.52588E-05);
  EXPECT_EQ(m.outputs[0].name, "Mic 01");  // id4 is NONE, so the response entity
  EXPECT_EQ(m.outputs[0].direction, 1);
  EXPECT_EQ(m.outputs[0].unit, "Pa");
  EXPECT_EQ(m.inputs[0].unit, "");
}

TEST(Uff58Test, SkipsOtherDatasetsWithANote) {
  const std::string d58 = FormatUff58({MakeRecord(2, true)});
  // A dataset 151 (text), then a binary dataset whose data hold a line that looks like -1.
  const std::string text = "    -1\n   151\nmodel\nNONE\n    -1\n" + d58 +
                           "    -1\n  2414b     1     2           1           8     0     0     "
                           "      0           0\nheader line\n\n    -1\n\n    -1\n" +
                           d58;
  const Uff58File f = ParseUff58(text, "mixed.uff");
  ASSERT_EQ(f.records.size(), 2u);
  EXPECT_EQ(f.records[0].line, 7);
  ASSERT_EQ(f.notes.size(), 2u);
  EXPECT_EQ(f.notes[0], "dataset 151 at line 2 skipped.");
  EXPECT_TRUE(UffContains(f.notes[1], "dataset 2414b at line ")) << f.notes[1];
  EXPECT_EQ(f.records[1].y, f.records[0].y);
  const std::string info = DescribeUff58(f);
  EXPECT_TRUE(UffContains(info, "note: dataset 151 at line 2 skipped.")) << info;
}

TEST(Uff58Test, ReadsTouchingFieldsByColumn) {
  // Record 6 with a 10-byte entity touching its node, record 7 with x_min touching the spacing
  // field; data with touching negative values, positive values touching in 13 columns, a
  // Fortran D exponent and a leading +.
  const std::string text =
      "    -1\n    58\nid1\n\n\n\n\n"
      "    41234567890    2         3 ABCDEFGHIJ1234567890  -3 REF 1              1   3\n"
      "         2         8         1-1.000000E+00 5.000000E-01 0.000000E+00\n"
      "        18    0    0    0 Frequency            Hz\n"
      "         0    0    0    0 NONE                 NONE\n"
      "         0    0    0    0 NONE                 NONE\n"
      "         0    0    0    0 NONE                 NONE\n"
      "-1.47553E-02-1.72957E-02  1.0D+00 +2.5E+00\n"
      "1.0000000E+001.5000000E+00-7.000000E-01\n"
      " 4.00000E+00\n"
      "    -1\n";
  const Uff58File f = ParseUff58(text, "squeezed.uff");
  ASSERT_EQ(f.records.size(), 1u);
  const Uff58Record& r = f.records[0];
  EXPECT_EQ(r.function_type, 4);
  EXPECT_EQ(r.function_id, 1234567890);
  EXPECT_EQ(r.version, 2);
  EXPECT_EQ(r.load_case, 3);
  EXPECT_EQ(r.response_entity, "ABCDEFGHIJ");
  EXPECT_EQ(r.response_node, 1234567890);
  EXPECT_EQ(r.response_direction, -3);
  EXPECT_EQ(r.reference_entity, "REF 1");
  EXPECT_EQ(r.reference_node, 1);
  EXPECT_EQ(r.reference_direction, 3);
  EXPECT_EQ(r.x_min, -1.0);
  EXPECT_EQ(r.dx, 0.5);
  EXPECT_EQ(r.id2, "");
  const double want[] = {-1.47553E-02, -1.72957E-02, 1.0, 2.5, 1.0, 1.5, -0.7, 4.0};
  ASSERT_EQ(r.y.size(), 8u);
  for (int k = 0; k < 8; ++k) EXPECT_EQ(r.y[k].real(), want[k]) << k;
  EXPECT_EQ(r.x[7], -1.0 + 7 * 0.5);
}

TEST(Uff58Test, WrittenRecordsReadBackToTheWrittenPrecision) {
  for (int type : {2, 4, 5, 6}) {
    for (bool even : {true, false}) {
      const Uff58Record w = MakeRecord(type, even);
      const std::string text = FormatUff58({w, w});
      const Uff58File f = ParseUff58(text, "written.uff");
      ASSERT_EQ(f.records.size(), 2u);
      EXPECT_TRUE(f.notes.empty());
      const Uff58Record& r = f.records[1];
      const std::string what = fmt::format("type {} {}", type, even ? "even" : "uneven");
      ExpectHeaderEq(r, w);
      ASSERT_EQ(r.y.size(), w.y.size()) << what;
      const double tol = w.double_precision() ? kDoubleDigits : kSingleDigits;
      for (size_t k = 0; k < w.y.size(); ++k) {
        ExpectNear(r.y[k].real(), w.y[k].real(), tol, what + " re");
        ExpectNear(r.y[k].imag(), w.y[k].imag(), tol, what + " im");
        // The abscissa of uneven records is E13.5 in every precision.
        ExpectNear(r.x[k], w.x[k], even ? 0.0 : kSingleDigits, what + " x");
      }
      if (type == 4 && even) {
        // E20.12 keeps digits E13.5 would lose.
        EXPECT_NE(r.y[0].real(), -0.333333);
      }
    }
  }
}

TEST(Uff58Test, WriterRejectsWhatTheFormatCannotHold) {
  Uff58Record r = MakeRecord(2, true);
  r.y[3] = {1.0, 0.5};
  EXPECT_TRUE(UffContains(InvalidArgumentMessage([&] {
                            FormatUff58({MakeRecord(6, true), r});
                          }),
                          "FormatUff58(): record 2: ordinate type 2 is real, but y[3]"));
  r = MakeRecord(6, false);
  r.y[1] = {std::nan(""), 0.0};
  EXPECT_TRUE(UffContains(InvalidArgumentMessage([&] { FormatUff58({r}); }), "must be finite"));
  r = MakeRecord(6, false);
  r.response_entity = "ELEVEN CHAR";
  EXPECT_TRUE(UffContains(InvalidArgumentMessage([&] { FormatUff58({r}); }),
                          "response_entity must be at most 10"));
  r = MakeRecord(6, false);
  r.reference_direction = 10000;
  EXPECT_TRUE(UffContains(InvalidArgumentMessage([&] { FormatUff58({r}); }),
                          "reference_direction must be in"));
  r = MakeRecord(6, false);
  r.x.pop_back();
  EXPECT_TRUE(UffContains(InvalidArgumentMessage([&] { FormatUff58({r}); }), "one x per y"));
  r = MakeRecord(3, false);
  EXPECT_TRUE(UffContains(InvalidArgumentMessage([&] { FormatUff58({r}); }),
                          "ordinate_type must be 2, 4, 5 or 6"));
}

TEST(Uff58Test, FrfMatrixRoundTripsThroughRecords) {
  // Even grid: 1…8 Hz in 1 Hz steps, which x_min and dx in E13.5 reproduce.
  Eigen::VectorXd f(8);
  for (int k = 0; k < 8; ++k) f(k) = 1.0 + k;
  const FrfMatrix m = TwoByTwo(f);
  const std::vector<Uff58Record> recs = FrfRecords(m);
  ASSERT_EQ(recs.size(), 4u);
  EXPECT_TRUE(recs[0].even);
  EXPECT_EQ(recs[0].ordinate_type, 6);
  EXPECT_EQ(recs[0].function_type, 4);
  EXPECT_EQ(recs[1].id4, "w_tip");  // inputs outer, outputs inner
  EXPECT_EQ(recs[1].id5, "Va1");
  EXPECT_EQ(recs[1].response_node, 102);
  const FrfMatrix back =
      AssembleFrfMatrix(ParseUff58(FormatUff58(recs), "frf.uff").records, "frf.uff");
  EXPECT_EQ(back.function, FunctionType::kFrf);
  ASSERT_EQ(back.response.num_outputs(), 2);
  ASSERT_EQ(back.response.num_inputs(), 2);
  ASSERT_EQ(back.response.num_frequencies(), 8);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(back.outputs[i].name, m.outputs[i].name);
    EXPECT_EQ(back.outputs[i].node, m.outputs[i].node);
    EXPECT_EQ(back.outputs[i].direction, m.outputs[i].direction);
    EXPECT_EQ(back.outputs[i].unit, m.outputs[i].unit);
    EXPECT_EQ(back.inputs[i].name, m.inputs[i].name);
    EXPECT_EQ(back.inputs[i].node, m.inputs[i].node);
    EXPECT_EQ(back.inputs[i].unit, m.inputs[i].unit);
  }
  EXPECT_EQ(back.response.output_names()[1], "w_tip");
  const Eigen::VectorXd hz = back.response.grid().hz();
  for (int k = 0; k < 8; ++k) {
    EXPECT_NEAR(hz(k), f(k), f(k) * kGridUlps);
    for (int i = 0; i < 2; ++i) {
      for (int j = 0; j < 2; ++j) {
        const auto want = m.response(k, i, j), got = back.response(k, i, j);
        ExpectNear(got.real(), want.real(), kDoubleDigits, "re");
        ExpectNear(got.imag(), want.imag(), kDoubleDigits, "im");
      }
    }
  }

  // Uneven grid: the abscissa keeps E13.5's 6 digits.
  Eigen::VectorXd g(5);
  g << 10.0, 12.345678, 20.5, 31.0, 47.25;
  const FrfMatrix u = TwoByTwo(g);
  const std::vector<Uff58Record> urecs = FrfRecords(u);
  EXPECT_FALSE(urecs[0].even);
  const FrfMatrix uback =
      AssembleFrfMatrix(ParseUff58(FormatUff58(urecs), "u.uff").records, "u.uff");
  const Eigen::VectorXd uhz = uback.response.grid().hz();
  for (int k = 0; k < 5; ++k) ExpectNear(uhz(k), g(k), kSingleDigits, "uneven x");
  EXPECT_NE(uhz(1), g(1));

  // Channels without distinct DOFs get node i + 1, so the assembly still tells them apart.
  FrfMatrix z = TwoByTwo(f);
  for (auto& c : z.outputs) c.node = 0, c.direction = 0;
  const FrfMatrix zback = AssembleFrfMatrix(FrfRecords(z), "z");
  EXPECT_EQ(zback.outputs[0].node, 1);
  EXPECT_EQ(zback.outputs[1].node, 2);
  EXPECT_EQ(zback.outputs[1].name, "w_tip");
}

// Coherence records beside FRF records, in another order: each pair's coherence lands at its
// FRF entry, matched by node and direction.
TEST(Uff58Test, CoherenceBesideTheFrfIsKeptPerEntry) {
  Eigen::VectorXd f(4);
  f << 1.0, 2.0, 3.0, 4.0;
  const FrfMatrix frf = TwoByTwo(f);
  FrfMatrix coherence = TwoByTwo(f);
  coherence.function = FunctionType::kCoherence;
  for (int k = 0; k < 4; ++k)
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j) coherence.response(k, i, j) = 0.5 + 0.1 * k + 0.02 * i + 0.01 * j;
  std::vector<Uff58Record> recs = FrfRecords(coherence);
  std::reverse(recs.begin(), recs.end());
  for (const Uff58Record& r : FrfRecords(frf)) recs.push_back(r);
  const FrfMatrix back =
      AssembleFrfMatrix(ParseUff58(FormatUff58(recs), "coh.uff").records, "coh.uff");
  EXPECT_EQ(back.function, FunctionType::kFrf);
  ASSERT_TRUE(back.coherence.has_value());
  EXPECT_EQ(back.outputs[0].name, "Vs1");
  for (int k = 0; k < 4; ++k)
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j) {
        EXPECT_NEAR((*back.coherence)(k, i, j).real(), 0.5 + 0.1 * k + 0.02 * i + 0.01 * j, 1e-12);
        EXPECT_NEAR(std::abs(back.response(k, i, j) - frf.response(k, i, j)), 0.0, 1e-12);
      }
  // Selecting channels selects the coherence with them.
  const FrfMatrix one = lti::SelectChannels(back, {"w_tip"}, {"Va2"});
  ASSERT_TRUE(one.coherence.has_value());
  EXPECT_NEAR((*one.coherence)(2, 0, 0).real(), 0.5 + 0.2 + 0.02 + 0.01, 1e-12);

  // Coherence for one pair only, or above 1: refused, naming the file.
  std::vector<Uff58Record> partial = FrfRecords(frf);
  partial.push_back(FrfRecords(coherence)[0]);
  std::string e = InvalidArgumentMessage([&] { AssembleFrfMatrix(partial, "lab.uff"); });
  EXPECT_TRUE(UffContains(e, "no coherence record holds response 102:+Z")) << e;
  EXPECT_TRUE(UffContains(e, "(file lab.uff)")) << e;
  coherence.response(1, 1, 0) = 1.5;
  std::vector<Uff58Record> high = FrfRecords(frf);
  for (const Uff58Record& r : FrfRecords(coherence)) high.push_back(r);
  e = InvalidArgumentMessage([&] { AssembleFrfMatrix(high, "lab.uff"); });
  EXPECT_TRUE(UffContains(e, "the coherence of entry (2, 1) at 2 Hz is 1.5")) << e;
}

TEST(Uff58Test, AssemblyNamesTheMissingPair) {
  Eigen::VectorXd f(3);
  f << 1.0, 2.0, 3.0;
  std::vector<Uff58Record> recs = FrfRecords(TwoByTwo(f));
  recs.pop_back();  // output w_tip (102:+Z), input Va2 (2:S)
  const std::string e = InvalidArgumentMessage([&] { AssembleFrfMatrix(recs, "lab.uff"); });
  EXPECT_TRUE(UffContains(e, "no record holds response 102:+Z / reference 2:S")) << e;
  EXPECT_TRUE(UffContains(e, "(file lab.uff)")) << e;
}

TEST(Uff58Test, AssemblyNamesTheRecordWhoseAbscissaDiffers) {
  Eigen::VectorXd f(3);
  f << 1.0, 2.0, 3.0;
  std::vector<Uff58Record> recs = FrfRecords(TwoByTwo(f));
  recs[2].x[1] = 2.5;
  std::string e = InvalidArgumentMessage([&] { AssembleFrfMatrix(recs, "lab.uff"); });
  EXPECT_TRUE(UffContains(e, "record 3 (dataset at line 0) has the abscissa value 2.5 at point 2"))
      << e;
  recs = FrfRecords(TwoByTwo(f));
  recs[3].x.push_back(4.0);
  recs[3].y.push_back(0.0);
  e = InvalidArgumentMessage([&] { AssembleFrfMatrix(recs, "lab.uff"); });
  EXPECT_TRUE(UffContains(e, "record 4 (dataset at line 0) has 4 points, but record 1 has 3")) << e;
}

TEST(Uff58Test, AssemblyRejectsMixedFunctionTypesAndDuplicatePairs) {
  Eigen::VectorXd f(3);
  f << 1.0, 2.0, 3.0;
  std::vector<Uff58Record> recs = FrfRecords(TwoByTwo(f));
  recs[1].function_type = 2;
  std::string e = InvalidArgumentMessage([&] { AssembleFrfMatrix(recs, "lab.uff"); });
  EXPECT_TRUE(UffContains(e, "record 2 (dataset at line 0) is function type 2 (auto spectrum)"))
      << e;
  recs = FrfRecords(TwoByTwo(f));
  recs[3] = recs[0];
  e = InvalidArgumentMessage([&] { AssembleFrfMatrix(recs, "lab.uff"); });
  EXPECT_TRUE(UffContains(e,
                          "record 1 (dataset at line 0) and record 4 (dataset at line 0) both "
                          "hold response 101:+Z / reference 1:S"))
      << e;
  recs = FrfRecords(TwoByTwo(f));
  for (auto& r : recs) r.function_type = 7;
  e = InvalidArgumentMessage([&] { AssembleFrfMatrix(recs, "lab.uff"); });
  EXPECT_TRUE(UffContains(e, "function type 7 (auto correlation), which has no FrfMatrix")) << e;
  EXPECT_TRUE(UffContains(InvalidArgumentMessage([&] { AssembleFrfMatrix({}, "lab.uff"); }),
                          "no dataset 58"));
}

TEST(Uff58Test, ReadsBigEndianBinary) {
  // The shared little-endian sample with each 4-byte value reversed and byte order 2.
  std::string bytes = ReadBytes(DataPath("Sample_UFF58b_bin.uff"));
  size_t payload = 0;
  for (int lines = 0; lines < 13; ++lines) payload = bytes.find('\n', payload) + 1;
  const size_t n = 317168;  // announced in the sample's 58b line
  ASSERT_EQ(bytes.size(), payload + n + 8);
  for (size_t k = payload; k < payload + n; k += 4) std::reverse(&bytes[k], &bytes[k] + 4);
  const size_t field = bytes.find("58b") + 3;
  ASSERT_EQ(bytes.substr(field, 6), "     1");
  bytes[field + 5] = '2';
  const Uff58File big = ParseUff58(bytes, "big.uff");
  const Uff58File little = ReadUff58(DataPath("Sample_UFF58b_bin.uff"));
  ASSERT_EQ(big.records.size(), 1u);
  EXPECT_EQ(big.records[0].y, little.records[0].y);

  // Every precision and spacing, in both byte orders, from values packed by the test.
  const uint16_t probe = 1;
  unsigned char low = 0;
  std::memcpy(&low, &probe, 1);
  ASSERT_EQ(low, 1) << "MakeBinary assumes a little-endian host";
  for (int type : {2, 4, 5, 6}) {
    for (bool even : {true, false}) {
      const Uff58Record w = MakeRecord(type, even);
      const Uff58File le = ParseUff58(MakeBinary(w, false), "le.uff");
      const Uff58File be = ParseUff58(MakeBinary(w, true), "be.uff");
      ASSERT_EQ(le.records.size(), 1u);
      ASSERT_EQ(be.records.size(), 1u);
      EXPECT_EQ(be.records[0].y, le.records[0].y);
      EXPECT_EQ(be.records[0].x, le.records[0].x);
      for (size_t k = 0; k < w.y.size(); ++k) {
        const double re = w.y[k].real();
        const double want = w.double_precision() ? re : static_cast<double>(static_cast<float>(re));
        EXPECT_EQ(le.records[0].y[k].real(), want) << type << " " << even << " " << k;
        if (!even) {
          const double x = w.double_precision() ? w.x[k] : static_cast<float>(w.x[k]);
          EXPECT_EQ(le.records[0].x[k], x);
        }
      }
    }
  }
}

TEST(Uff58Test, BinaryToleratesALineBreakBeforeTheClosingDelimiter) {
  const Uff58Record w = MakeRecord(6, false);
  const Uff58File f = ParseUff58(MakeBinary(w, false, "\r\n") + MakeBinary(w, true), "s.uff");
  ASSERT_EQ(f.records.size(), 2u);
  ASSERT_EQ(f.notes.size(), 1u);
  EXPECT_EQ(f.notes[0],
            "dataset 58b at line 2: 2 stray line-break byte(s) before the closing -1 skipped.");
  EXPECT_EQ(f.records[1].y, f.records[0].y);
}

TEST(Uff58Test, ErrorsNameTheSourceTheDatasetLineAndWhatWasExpected) {
  const std::string good = FormatUff58({MakeRecord(2, true)});
  const auto parse = [](const std::string& text) {
    return InvalidArgumentMessage([&] { ParseUff58(text, "lab.uff"); });
  };
  // `text` with `count` characters from the first occurrence of `what` replaced by `by`.
  const auto edited = [](std::string text, const std::string& what, size_t count,
                         const std::string& by) {
    return text.replace(text.find(what), count, by);
  };
  // Ordinate type 3 on line 9 (record 7).
  std::string e = parse(edited(good, "         2         7", 10, "         3"));
  EXPECT_TRUE(UffContains(e, "record 7 field 1 (ordinate data type) must be 2 (real single)")) << e;
  EXPECT_TRUE(UffContains(e, "(file lab.uff, dataset 58 at line 2, line 9, columns 1-10)")) << e;
  // Truncated data.
  e = parse(good.substr(0, good.rfind("    -1") - 14));
  EXPECT_TRUE(UffContains(e, "the file ends after 6 of the 7 data values that 7 points need")) << e;
  // The data stop early.
  std::string t = good;
  t.erase(t.find('\n', t.find("-1.23457E-120")) + 1, 14);
  e = parse(t);
  EXPECT_TRUE(UffContains(e, "closes with -1 after 6 of the 7 data values")) << e;
  // Text outside a dataset.
  e = parse("hello\n" + good);
  EXPECT_TRUE(UffContains(e,
                          "expected the -1 in columns 1-6 that opens a dataset; got \"hello\" "
                          "(file lab.uff, line 1)"))
      << e;
  // A malformed integer field in record 6.
  e = parse(edited(good, "  101", 5, "  1x1"));
  EXPECT_TRUE(UffContains(e,
                          "record 6 field 6 (response node) must be an integer; got \"       "
                          "1x1\" (file lab.uff, dataset 58 at line 2, line 8, columns 42-51)"))
      << e;
  // A header claiming 2^40 points, and binary data announced beyond the end of the file.
  e = parse(edited(good, "         2         7         1", 30, "2 1099511627776 1"));
  EXPECT_TRUE(UffContains(e, "record 7 announces 1099511627776 points")) << e;
  const std::string bin = MakeBinary(MakeRecord(5, true), false);
  e = parse(edited(bin, "          56", 12, "549755813888"));  // 2^39 bytes, the most I12 holds
  EXPECT_TRUE(UffContains(e, "announces 549755813888 bytes of binary data")) << e;
  EXPECT_TRUE(UffContains(e, "dataset 58b at line 2, byte offset")) << e;
  e = parse(edited(bin, "          56", 12, "          48"));
  EXPECT_TRUE(UffContains(e,
                          "record 7 announces 7 points of 8 bytes (complex single), which do "
                          "not make the 48 bytes"))
      << e;
  EXPECT_TRUE(UffContains(parse(""), "no UFF dataset found")) << parse("");
  EXPECT_TRUE(
      UffContains(InvalidArgumentMessage([] { ReadUff58("/nonexistent/x.uff"); }), "cannot open"));
}

// Parses `bytes` and assembles what it can; returns true if it parsed, false if it threw
// std::invalid_argument naming the source. Anything else is a test failure.
bool ParsesOrThrowsInvalidArgument(const std::string& bytes, const std::string& what) {
  try {
    const Uff58File f = ParseUff58(bytes, "fuzz.uff");
    try {
      if (!f.records.empty()) AssembleFrfMatrix(f.records, "fuzz.uff");
    } catch (const std::invalid_argument& e) {
      EXPECT_TRUE(UffContains(e.what(), "AssembleFrfMatrix(): ")) << what << ": " << e.what();
    }
    DescribeUff58(f);
    return true;
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(UffContains(e.what(), "ParseUff58(): ") && UffContains(e.what(), "fuzz.uff"))
        << what << ": " << e.what();
    return false;
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": " << typeid(e).name() << ": " << e.what();
    return false;
  }
}

// The first `lines` lines of a sample file with the closing -1 and its header numbers (given
// as the fields to replace, each by a field of the same width) adjusted, so that it is valid.
std::string ValidPrefix(const std::string& file, int lines, const std::string& eol,
                        const std::vector<std::pair<std::string, std::string>>& fields) {
  std::string bytes = ReadBytes(DataPath(file));
  size_t end = 0;
  for (int k = 0; k < lines; ++k) end = bytes.find('\n', end) + 1;
  bytes = bytes.substr(0, end) + "    -1" + eol;
  for (const auto& [from, to] : fields) bytes.replace(bytes.find(from), from.size(), to);
  return bytes;
}

TEST(Uff58Test, HostileInputEitherParsesOrThrowsInvalidArgument) {
  // Valid prefixes of the samples keep the loops fast under ASan: 600 of the ASCII sample's
  // points (13 header lines, 100 data lines), 400 of the PSD's, and 2000 of the binary one's.
  const std::string ascii =
      ValidPrefix("Sample_UFF58_ascii.uff", 13 + 100, "\n", {{"     79292", "       600"}});
  const std::string psd =
      ValidPrefix("sample_dataset58_psd.uff", 13 + 200, "\n", {{"      3201", "       400"}});
  std::string binary = ReadBytes(DataPath("Sample_UFF58b_bin.uff"));
  {
    size_t payload = 0;
    for (int k = 0; k < 13; ++k) payload = binary.find('\n', payload) + 1;
    binary = binary.substr(0, payload + 8000) + "    -1\r\n";
    binary.replace(binary.find("     79292"), 10, "      2000");
    binary.replace(binary.find("      317168"), 12, "        8000");
  }
  for (const std::string& b : {ascii, psd, binary}) {
    const Uff58File f = ParseUff58(b, "prefix.uff");
    ASSERT_EQ(f.records.size(), 1u);
    EXPECT_TRUE(f.notes.empty());
  }
  // The full samples, cut at 40 positions each (the data of the prefixes are a small part).
  for (const char* file :
       {"Sample_UFF58_ascii.uff", "Sample_UFF58b_bin.uff", "sample_dataset58_psd.uff"}) {
    const std::string bytes = ReadBytes(DataPath(file));
    for (size_t k = 1; k < 41; ++k) {
      const size_t at = bytes.size() * k / 41 + k % 13;
      EXPECT_FALSE(ParsesOrThrowsInvalidArgument(bytes.substr(0, at),
                                                 fmt::format("{} cut at {}", file, at)));
    }
  }
  const std::vector<std::pair<std::string, std::string>> inputs = {
      {"ascii prefix", ascii},
      {"binary prefix", binary},
      {"psd prefix", psd},
      {"written", FormatUff58({MakeRecord(6, false), MakeRecord(2, true)}) +
                      MakeBinary(MakeRecord(5, false), true)},
  };
  std::mt19937 rng(58);
  for (const auto& [name, bytes] : inputs) {
    ASSERT_TRUE(ParsesOrThrowsInvalidArgument(bytes, name)) << name;
    int parsed = 0, thrown = 0;
    const auto run = [&](const std::string& b, const std::string& what) {
      (ParsesOrThrowsInvalidArgument(b, name + ", " + what) ? parsed : thrown)++;
    };
    // (a) Truncations: 100 in the first 1500 bytes (headers) and 100 spread over the file.
    for (size_t k = 0; k < 100; ++k) {
      const size_t at = std::min(bytes.size(), k * 15);
      run(bytes.substr(0, at), fmt::format("cut at {}", at));
    }
    for (size_t k = 0; k < 100; ++k) {
      const size_t at = bytes.size() * k / 100 + k % 7;
      run(bytes.substr(0, std::min(at, bytes.size() - 1)), fmt::format("cut at {}", at));
    }
    EXPECT_GT(thrown, 150) << name << ": cut input must mostly be rejected";
    // (b) Single flipped bytes at seeded random positions, a third of them in the header.
    for (int k = 0; k < 500; ++k) {
      std::string b = bytes;
      const size_t limit = k % 3 == 0 ? std::min<size_t>(b.size(), 1200) : b.size();
      const size_t at = std::uniform_int_distribution<size_t>(0, limit - 1)(rng);
      b[at] = static_cast<char>(b[at] ^ std::uniform_int_distribution<int>(1, 255)(rng));
      run(b, fmt::format("byte {} flipped", at));
    }
    // (c) Header numbers overwritten with huge or negative values, in their columns and
    // squeezed wider (which shifts the rest of the line).
    const char* numbers[] = {"9999999999",    "-999999999", "2147483648", "-2147483649",
                             "1099511627776", "-1",         "0",          "99999999999999999999"};
    size_t line_start = 0;
    for (int line = 0; line < 14 && line_start < bytes.size(); ++line) {
      const size_t line_end = std::min(bytes.find('\n', line_start), bytes.size());
      for (size_t col = line_start; col + 10 <= line_end; col += 5) {
        for (const char* n : numbers) {
          std::string b = bytes;
          const std::string s(n);
          b.replace(col, std::min<size_t>(s.size(), 10), s);
          run(b, fmt::format("line {} column {} = {}", line + 1, col - line_start + 1, s));
        }
      }
      line_start = line_end + 1;
    }
    EXPECT_GT(parsed, 0) << name;
  }
}

TEST(Uff58Test, DescribesEachDatasetOnOneLine) {
  Uff58File f = ReadUff58(DataPath("Sample_UFF58b_bin.uff"));
  f.records.push_back(FrfRecords(TwoByTwo(Eigen::Vector3d(1.0, 2.0, 3.0)))[1]);
  f.notes.push_back("dataset 151 at line 12 skipped.");
  const std::string info = DescribeUff58(f);
  EXPECT_EQ(std::count(info.begin(), info.end(), '\n'), 3) << info;
  EXPECT_TRUE(UffContains(info,
                          "1: dataset 58b at line 2: time response (type 1); response "
                          "\"Mic 01\" 0:+X; reference \"NONE\" 0:S; 79292 points; even, "
                          "x_min 0 s, dx 1.52588e-05 s; real single; ordinate Pa\n"))
      << info;
  EXPECT_TRUE(UffContains(info,
                          "2: dataset 58 at line 0: frequency response function (type 4); "
                          "response \"w_tip\" 102:+Z; reference \"Va1\" 1:S; 3 points; even, "
                          "x_min 1 Hz, dx 1 Hz; complex double; ordinate m / V\n"))
      << info;
  EXPECT_TRUE(UffContains(info, "note: dataset 151 at line 12 skipped.\n")) << info;
}

TEST(Uff58Test, FunctionCodesFollowTheSpec) {
  EXPECT_EQ(Uff58FunctionCode(FunctionType::kTimeResponse), 1);
  EXPECT_EQ(Uff58FunctionCode(FunctionType::kAutoSpectrum), 2);
  EXPECT_EQ(Uff58FunctionCode(FunctionType::kCrossSpectrum), 3);
  EXPECT_EQ(Uff58FunctionCode(FunctionType::kFrf), 4);
  EXPECT_EQ(Uff58FunctionCode(FunctionType::kTransmissibility), 5);
  EXPECT_EQ(Uff58FunctionCode(FunctionType::kCoherence), 6);
  EXPECT_EQ(Uff58FunctionCode(FunctionType::kPsd), 9);
  EXPECT_EQ(Uff58FunctionName(4), "frequency response function");
  EXPECT_EQ(Uff58FunctionName(28), "phase compensation");
  EXPECT_EQ(Uff58FunctionName(29), "unknown function type");
}

}  // namespace
}  // namespace metabeam::io
