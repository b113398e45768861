#include "metabeam/io/frf_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include "metabeam/beam/twin.h"
#include "testing/frf_expect.h"
#include "testing/temp_dir.h"

namespace metabeam::io {
namespace {

namespace fs = std::filesystem;

// UFF58 writes complex doubles as E20.12: 13 significant digits, so each part is within half a
// unit in the 13th digit, 5e-13 of its magnitude (relative to the larger part for safety).
constexpr double kUffValueDigits = 5e-13;
// An uneven UFF abscissa is E13.5: 6 significant digits.
constexpr double kUffAbscissaDigits = 5e-6;
// An even UFF abscissa is rebuilt from x_min and dx; for these round grids the E13.5 values
// are exact, so x_min + k·dx reproduces each frequency to round-off.
constexpr double kUffEvenAbscissa = 1e-12;

struct FrfFileDir : testing::TempDir {
  FrfFileDir() : testing::TempDir("metabeam_frf_file") {}
};

// The seed twin's response of every channel (7 sensors and the base and tip channels, from the
// 7 actuators and the base excitation), as a lab would record it: named channels, node and
// direction ids, units.
FrfMatrix TwinFrf(const lti::FrequencyGrid& grid) {
  const beam::Twin twin = beam::BuildTwin(beam::BeamSpec::Seed());
  FrfMatrix m;
  m.response = twin.plant.FullResponse(grid);
  for (int i = 0; i < m.response.num_outputs(); ++i)
    m.outputs.push_back({m.response.output_names()[static_cast<size_t>(i)], 101 + i, 3, "V"});
  for (int j = 0; j < m.response.num_inputs(); ++j)
    m.inputs.push_back({m.response.input_names()[static_cast<size_t>(j)], 1 + j, 0, "V"});
  m.function = FunctionType::kFrf;
  m.Validate();
  return m;
}

using testing::ExpectSameChannels;

// Values within `tol` of each entry's magnitude, frequencies within `f_tol` relative.
void ExpectSameResponse(const FrfMatrix& back, const FrfMatrix& written, double tol, double f_tol) {
  ExpectSameChannels(back.outputs, written.outputs);
  ExpectSameChannels(back.inputs, written.inputs);
  EXPECT_EQ(back.function, written.function);
  const lti::FrequencyResponse &a = back.response, &b = written.response;
  ASSERT_EQ(a.num_frequencies(), b.num_frequencies());
  ASSERT_EQ(a.num_outputs(), b.num_outputs());
  ASSERT_EQ(a.num_inputs(), b.num_inputs());
  const Eigen::VectorXd fa = a.grid().hz(), fb = b.grid().hz();
  for (Eigen::Index k = 0; k < fb.size(); ++k) {
    if (f_tol == 0.0) {
      ASSERT_EQ(fa(k), fb(k)) << k;
    } else {
      ASSERT_LE(std::abs(fa(k) - fb(k)), f_tol * fb(k)) << k;
    }
  }
  for (size_t k = 0; k < b.data().size(); ++k) {
    const std::complex<double> x = a.data()[k], y = b.data()[k];
    if (tol == 0.0) {
      ASSERT_EQ(x, y) << k;
    } else {
      const double scale = std::max(std::abs(y.real()), std::abs(y.imag()));
      ASSERT_LE(std::abs(x.real() - y.real()), tol * scale) << k;
      ASSERT_LE(std::abs(x.imag() - y.imag()), tol * scale) << k;
    }
  }
}

TEST(FrfFileTest, TwinFrfRoundTripsThroughEveryFormatToTheWrittenPrecision) {
  FrfFileDir dir;
  // A log grid (uneven abscissa) and a linear one (even abscissa: UFF writes x_min and dx).
  const FrfMatrix uneven = TwinFrf(lti::FrequencyGrid::LogarithmicHz(1.0, 2000.0, 300));
  const FrfMatrix even = TwinFrf(lti::FrequencyGrid::LinearHz(2.0, 2000.0, 1000));
  ASSERT_EQ(uneven.response.num_outputs(), 9);
  ASSERT_EQ(uneven.response.num_inputs(), 8);
  for (const FrfMatrix* m : {&uneven, &even}) {
    const bool is_even = m == &even;
    for (const char* ext : {"mat", "csv", "uff"}) {
      SCOPED_TRACE(std::string(ext) + (is_even ? " even" : " uneven"));
      const std::string path = dir / (std::string("twin.") + ext);
      WriteFrfFile(*m, path);
      const FrfMatrix back = ReadFrfFile(path);
      if (std::string(ext) == "uff") {
        ExpectSameResponse(back, *m, kUffValueDigits,
                           is_even ? kUffEvenAbscissa : kUffAbscissaDigits);
      } else {
        ExpectSameResponse(back, *m, 0.0, 0.0);  // MAT and CSV keep every bit
      }
    }
  }
}

TEST(FrfFileTest, ConversionsKeepNamesIdsUnitsAndTheAbscissa) {
  FrfFileDir dir;
  const FrfMatrix m = TwinFrf(lti::FrequencyGrid::LinearHz(5.0, 500.0, 100));
  WriteFrfFile(m, dir / "a.uff");
  WriteFrfFile(ReadFrfFile(dir / "a.uff"), dir / "b.mat");
  WriteFrfFile(ReadFrfFile(dir / "b.mat"), dir / "c.csv");
  WriteFrfFile(ReadFrfFile(dir / "c.csv"), dir / "d.uff");
  ExpectSameResponse(ReadFrfFile(dir / "d.uff"), m, kUffValueDigits, kUffEvenAbscissa);
  // UFF → MAT → CSV → UFF loses nothing beyond the first UFF write: the last file is the first.
  std::ifstream a(dir / "a.uff", std::ios::binary), d(dir / "d.uff", std::ios::binary);
  const std::string text_a((std::istreambuf_iterator<char>(a)), {});
  const std::string text_d((std::istreambuf_iterator<char>(d)), {});
  EXPECT_EQ(text_a, text_d);
}

TEST(FrfFileTest, FormatFollowsTheExtension) {
  EXPECT_EQ(FrfFormatOf("x.uff"), FrfFormat::kUff58);
  EXPECT_EQ(FrfFormatOf("dir.v2/X.UNV"), FrfFormat::kUff58);
  EXPECT_EQ(FrfFormatOf("x.58"), FrfFormat::kUff58);
  EXPECT_EQ(FrfFormatOf("x.Mat"), FrfFormat::kMat);
  EXPECT_EQ(FrfFormatOf("x.csv"), FrfFormat::kCsv);
  for (const char* bad : {"x.xlsx", "x", "uff", "x.uff.bak"}) {
    try {
      FrfFormatOf(bad);
      ADD_FAILURE() << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace metabeam::io
