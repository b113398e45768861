#include "metabeam/digital/export.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "testing/errors.h"
#include "testing/seed_rate.h"

namespace metabeam::digital {
namespace {

using testing::kSeedFsHz;

control::ResonantLowPass ExportLaw(double fc_hz, double gain = 6.9, double sign = -1.0,
                                   double zeta = 0.1) {
  return {sign, gain, zeta, 2 * std::numbers::pi * fc_hz};
}

// Seven cells from the seed's 40 Hz to 2.5 kHz, both loop signs; the gains keep every
// coefficient inside Q3.13 (±4) so that the same bank serves the 16-bit formats.
std::vector<control::ResonantLowPass> SevenLaws() {
  return {ExportLaw(40.0),
          ExportLaw(120.0, 6.9, 1.0),
          ExportLaw(300.0),
          ExportLaw(500.0),
          ExportLaw(800.0, 6.9, 1.0),
          ExportLaw(1500.0, 4.0),
          ExportLaw(2500.0, 1.5, 1.0)};
}

FixedPointSpec Spec(FixedFormat coefficients, FixedFormat signals, Rounding rounding) {
  FixedPointSpec s;
  s.coefficients = coefficients;
  s.signals = signals;
  s.rounding = rounding;
  return s;
}

bool SameBits(double a, double b) {
  return std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b);
}

using testing::InvalidArgumentMessage;

// ---- Compiling and running the C header -------------------------------------------------------

bool HaveCCompiler() { return std::system("command -v cc >/dev/null 2>&1") == 0; }

// A fresh directory for one compilation.
std::filesystem::path ScratchDir(const std::string& tag) {
  static int counter = 0;
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() /
      fmt::format("metabeam_export_test_{}_{}_{}", ::getpid(), tag, counter++);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

void WriteFile(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

constexpr const char* kCFlags = "-std=c99 -Wall -Wextra -Werror -pedantic";

// Compiles `dir/driver.c` (which includes "bank.h") as strict C99; with `trap_overflow` any
// signed overflow aborts the program (UBSan if it links, else -ftrapv). Returns the compiler's
// output on failure, empty on success.
std::string CompileDriver(const std::filesystem::path& dir, bool trap_overflow) {
  const std::string base = std::string("cc ") + kCFlags + " -O2 -o '" + (dir / "driver").string() +
                           "' '" + (dir / "driver.c").string() + "' 2>'" +
                           (dir / "cc.log").string() + "'";
  if (trap_overflow) {
    if (std::system((base + " -fsanitize=undefined -fno-sanitize-recover=all").c_str()) == 0)
      return {};
    if (std::system((base + " -ftrapv").c_str()) == 0) return {};
  } else if (std::system(base.c_str()) == 0) {
    return {};
  }
  return "cc failed:\n" + ReadFile(dir / "cc.log");
}

// What the driver printed: per sample and cell the bank's double and fixed outputs, the bank's
// saturation count, then per cell the fixed outputs and saturations of metabeam_biquad_step_q
// called directly.
struct DriverRun {
  std::vector<std::vector<double>> u;     // [sample][cell]
  std::vector<std::vector<int64_t>> u_q;  // [sample][cell]
  int64_t bank_saturations = 0;
  std::vector<std::vector<int64_t>> y_q;  // [cell][sample]
  std::vector<int64_t> cell_saturations;  // [cell]
};

// Cell i of the bank sees the input shifted by 7 i samples, so cells differ in what they see.
size_t Shifted(size_t k, size_t i, size_t n) { return (k + 7 * i) % n; }

// Writes the header and a driver over (x, x_q), compiles and runs it; fails the test (returns
// false) if any step fails.
bool RunDriver(const ControllerExport& e, const std::vector<double>& x,
               const std::vector<int64_t>& x_q, bool trap_overflow, DriverRun* run) {
  const std::filesystem::path dir = ScratchDir("run");
  WriteFile(dir / "bank.h", ControllerExportCHeader(e));
  const char* signal_type = e.fixed.signals.word > 32 ? "int64_t" : "int32_t";
  std::string c = fmt::format(
      "#include <inttypes.h>\n#include <stdio.h>\n#include \"bank.h\"\n\n#define N {}\n"
      "static const double x[N] = {{",
      x.size());
  for (double v : x) c += fmt::format("{:.17g}, ", v);
  c += "};\nstatic const int64_t x_q[N] = {";
  for (int64_t v : x_q) c += fmt::format("INT64_C({}), ", v);
  c += "};\n\n";
  c += fmt::format(
      "int main(void) {{\n"
      "  metabeam_bank_state state = {{0}};\n"
      "  metabeam_bank_state_q state_q = {{0}};\n"
      "  int i, k;\n"
      "  for (k = 0; k < N; ++k) {{\n"
      "    double y[METABEAM_BANK_CELLS], u[METABEAM_BANK_CELLS];\n"
      "    int64_t y_q[METABEAM_BANK_CELLS];\n"
      "    {0} u_q[METABEAM_BANK_CELLS];\n"
      "    for (i = 0; i < METABEAM_BANK_CELLS; ++i) {{\n"
      "      y[i] = x[(k + 7 * i) % N];\n"
      "      y_q[i] = x_q[(k + 7 * i) % N];\n"
      "    }}\n"
      "    metabeam_bank_step(y, u, state.s);\n"
      "    metabeam_bank_step_q(y_q, u_q, state_q.s, &state_q.saturations);\n"
      "    for (i = 0; i < METABEAM_BANK_CELLS; ++i)\n"
      "      printf(\"%.17g %\" PRId64 \"\\n\", u[i], (int64_t)u_q[i]);\n"
      "  }}\n"
      "  printf(\"%\" PRId32 \"\\n\", state_q.saturations);\n"
      "  for (i = 0; i < METABEAM_BANK_CELLS; ++i) {{\n"
      "    int64_t s[2] = {{0, 0}};\n"
      "    int32_t saturations = 0;\n"
      "    for (k = 0; k < N; ++k)\n"
      "      printf(\"%\" PRId64 \"\\n\", (int64_t)metabeam_biquad_step_q(\n"
      "                                 metabeam_bank_coeffs_q[i], s, x_q[k], &saturations));\n"
      "    printf(\"%\" PRId32 \"\\n\", saturations);\n"
      "  }}\n"
      "  return 0;\n"
      "}}\n",
      signal_type);
  WriteFile(dir / "driver.c", c);
  const std::string compile_error = CompileDriver(dir, trap_overflow);
  if (!compile_error.empty()) {
    ADD_FAILURE() << compile_error << "\nheader in " << dir;
    return false;
  }
  const std::string command =
      "'" + (dir / "driver").string() + "' >'" + (dir / "out.txt").string() + "' 2>&1";
  if (std::system(command.c_str()) != 0) {
    ADD_FAILURE() << "the driver failed:\n" << ReadFile(dir / "out.txt");
    return false;
  }
  std::ifstream in(dir / "out.txt");
  const size_t n = e.cells.size(), samples = x.size();
  run->u.assign(samples, std::vector<double>(n));
  run->u_q.assign(samples, std::vector<int64_t>(n));
  for (size_t k = 0; k < samples; ++k) {
    for (size_t i = 0; i < n; ++i) {
      std::string token;
      in >> token >> run->u_q[k][i];
      run->u[k][i] = std::strtod(token.c_str(), nullptr);
    }
  }
  in >> run->bank_saturations;
  run->y_q.assign(n, std::vector<int64_t>(samples));
  run->cell_saturations.assign(n, 0);
  for (size_t i = 0; i < n; ++i) {
    for (size_t k = 0; k < samples; ++k) in >> run->y_q[i][k];
    in >> run->cell_saturations[i];
  }
  if (!in) {
    ADD_FAILURE() << "could not read the driver's output in " << dir;
    return false;
  }
  std::filesystem::remove_all(dir);
  return true;
}

// A deterministic input in signal units: steps, a sine, then values that saturate the output and
// the input word.
std::vector<double> TestInput(const FixedFormat& signals) {
  std::vector<double> x;
  for (int k = 0; k < 60; ++k) x.push_back(k < 30 ? 1.0 : -0.25);
  for (int k = 0; k < 200; ++k)
    x.push_back(0.7 * std::sin(2 * std::numbers::pi * 480.0 * k / kSeedFsHz));
  const double big = signals.largest();
  for (int k = 0; k < 60; ++k) x.push_back((k / 10) % 2 == 0 ? 0.9 * big : -0.9 * big);
  for (int k = 0; k < 40; ++k) x.push_back((k / 8) % 2 == 0 ? 50.0 * big : -50.0 * big);
  for (int k = 0; k < 40; ++k) x.push_back(0.0);
  return x;
}

// The same input as integers in the signal format (nearest); the largest magnitudes lie beyond
// the signal word and must saturate there. The double path sees exactly these values.
std::vector<int64_t> ToSignalIntegers(const std::vector<double>& x, const FixedFormat& signals) {
  std::vector<int64_t> q;
  for (double v : x)
    q.push_back(static_cast<int64_t>(std::nearbyint(std::ldexp(v, signals.fraction))));
  return q;
}

// Runs the header over the test input and compares it with BiquadDouble and BiquadFixed: the
// double path to the bit, the fixed path and the saturation counts exactly.
void ExpectHeaderMatchesLibrary(const ControllerExport& e, bool trap_overflow = false) {
  const std::vector<double> x_signal = TestInput(e.fixed.signals);
  const std::vector<int64_t> x_q = ToSignalIntegers(x_signal, e.fixed.signals);
  std::vector<double> x;  // the integers' values, so both paths see the same numbers
  for (int64_t v : x_q) x.push_back(std::ldexp(static_cast<double>(v), -e.fixed.signals.fraction));
  DriverRun run;
  if (!RunDriver(e, x, x_q, trap_overflow, &run)) return;
  const size_t n = e.cells.size(), samples = x.size();
  int64_t total_saturations = 0;
  for (size_t i = 0; i < n; ++i) {
    BiquadDouble bank_double(e.cells[i].biquad);
    BiquadFixed bank_fixed(e.cells[i].biquad, e.fixed), direct(e.cells[i].biquad, e.fixed);
    int double_mismatches = 0, fixed_mismatches = 0;
    for (size_t k = 0; k < samples; ++k) {
      const size_t j = Shifted(k, i, samples);
      const double want = bank_double.Step(x[j]);
      if (!SameBits(run.u[k][i], want) && double_mismatches++ < 3) {
        ADD_FAILURE() << e.cells[i].name << " sample " << k << ": C " << run.u[k][i]
                      << " vs BiquadDouble " << want;
      }
      const auto fixed_of = [&](double y) {
        return static_cast<int64_t>(std::ldexp(y, e.fixed.signals.fraction));
      };
      const int64_t want_q = fixed_of(bank_fixed.Step(x[j]));
      const int64_t want_direct = fixed_of(direct.Step(x[k]));
      if ((run.u_q[k][i] != want_q || run.y_q[i][k] != want_direct) && fixed_mismatches++ < 3) {
        ADD_FAILURE() << e.cells[i].name << " sample " << k << ": C bank " << run.u_q[k][i]
                      << " vs BiquadFixed " << want_q << "; C direct " << run.y_q[i][k] << " vs "
                      << want_direct;
      }
    }
    EXPECT_EQ(double_mismatches, 0) << e.cells[i].name;
    EXPECT_EQ(fixed_mismatches, 0) << e.cells[i].name;
    EXPECT_EQ(run.cell_saturations[i], direct.saturations()) << e.cells[i].name;
    // The input drives every cell into saturation, so the counts are a real comparison.
    EXPECT_GT(direct.saturations(), 0) << e.cells[i].name;
    total_saturations += bank_fixed.saturations();
  }
  EXPECT_EQ(run.bank_saturations, total_saturations);
}

// ---- Tests ------------------------------------------------------------------------------------

TEST(ExportTest, MakeControllerExportNamesTheCellsAndDiscretizesEachLaw) {
  const std::vector<control::ResonantLowPass> laws = SevenLaws();
  const ControllerExport e =
      MakeControllerExport(laws, kSeedFsHz, Discretization::kZoh, 2, FixedPointSpec{}, "seed.toml");
  EXPECT_EQ(e.fs_hz, kSeedFsHz);
  EXPECT_EQ(e.method, Discretization::kZoh);
  EXPECT_EQ(e.delay_samples, 2);
  EXPECT_EQ(e.source, "seed.toml");
  ASSERT_EQ(e.cells.size(), laws.size());
  for (size_t i = 0; i < laws.size(); ++i) {
    EXPECT_EQ(e.cells[i].name, fmt::format("C{}", i + 1));
    EXPECT_EQ(e.cells[i].law.omega_c, laws[i].omega_c);
    const Biquad want = Discretize(laws[i], kSeedFsHz, Discretization::kZoh);
    EXPECT_TRUE(SameBits(e.cells[i].biquad.b1, want.b1) && SameBits(e.cells[i].biquad.a1, want.a1))
        << i;
  }
}

TEST(ExportTest, JsonHoldsTheFieldsAndRoundTripsTheCoefficientsBitForBit) {
  const std::vector<control::ResonantLowPass> laws = SevenLaws();
  for (Rounding rounding : {Rounding::kNearest, Rounding::kTruncate}) {
    const FixedPointSpec spec = Spec({32, 29}, {32, 27}, rounding);
    const ControllerExport e = MakeControllerExport(laws, kSeedFsHz, Discretization::kTustinPrewarp,
                                                    1, spec, "examples/seed.toml");
    const nlohmann::json j = nlohmann::json::parse(ControllerExportJson(e));
    EXPECT_EQ(j.at("format"), "metabeam-controller-bank");
    EXPECT_EQ(j.at("version"), 1);
    EXPECT_EQ(j.at("convention"),
              "H(z) = (b0 + b1 z^-1 + b2 z^-2)/(1 + a1 z^-1 + a2 z^-2); transposed direct form II");
    EXPECT_EQ(j.at("fs_hz").get<double>(), kSeedFsHz);
    EXPECT_EQ(j.at("discretization"), "tustin_prewarp");
    EXPECT_EQ(j.at("delay_samples"), 1);
    EXPECT_EQ(j.at("source"), "examples/seed.toml");
    const nlohmann::json& fp = j.at("fixed_point");
    EXPECT_EQ(fp.at("coefficients").at("word"), 32);
    EXPECT_EQ(fp.at("coefficients").at("fraction"), 29);
    EXPECT_EQ(fp.at("signals").at("word"), 32);
    EXPECT_EQ(fp.at("signals").at("fraction"), 27);
    EXPECT_EQ(fp.at("rounding"), rounding == Rounding::kNearest ? "nearest" : "truncate");
    ASSERT_EQ(j.at("cells").size(), laws.size());
    const char* names[5] = {"b0", "b1", "b2", "a1", "a2"};
    for (size_t i = 0; i < laws.size(); ++i) {
      const nlohmann::json& cell = j.at("cells")[i];
      EXPECT_EQ(cell.at("name"), fmt::format("C{}", i + 1));
      EXPECT_EQ(cell.at("law").at("sign").get<double>(), laws[i].sign);
      EXPECT_EQ(cell.at("law").at("gain").get<double>(), laws[i].gain);
      EXPECT_EQ(cell.at("law").at("zeta").get<double>(), laws[i].zeta);
      EXPECT_TRUE(SameBits(cell.at("law").at("omega_c_rad_s").get<double>(), laws[i].omega_c));
      EXPECT_EQ(cell.at("law").at("fc_hz").get<double>(), laws[i].omega_c / (2 * std::numbers::pi));
      const Biquad c = Discretize(laws[i], kSeedFsHz, Discretization::kTustinPrewarp);
      const double want[5] = {c.b0, c.b1, c.b2, c.a1, c.a2};
      const BiquadFixed fixed(c, spec);
      for (int k = 0; k < 5; ++k) {
        EXPECT_TRUE(SameBits(cell.at("double").at(names[k]).get<double>(), want[k]))
            << i << " " << names[k];
        EXPECT_EQ(cell.at("fixed").at(names[k]).get<int64_t>(), fixed.integer_coefficients()[k])
            << i << " " << names[k];
      }
      const QuantizationReport r = AnalyzeQuantization(c, spec);
      const nlohmann::json& qj = cell.at("quantization");
      EXPECT_TRUE(SameBits(qj.at("max_coefficient_error").get<double>(), r.max_coefficient_error));
      EXPECT_TRUE(SameBits(qj.at("pole_displacement").get<double>(), r.pole_displacement));
      EXPECT_EQ(qj.at("stable").get<bool>(), r.stable);
      EXPECT_TRUE(SameBits(qj.at("output_error_bound").get<double>(), r.output_error_bound));
    }
  }
}

TEST(ExportTest, JsonWritesNullForTheErrorBoundOfAnUnstableQuantization) {
  // With no fraction bits a2 ≈ 0.94 rounds to 1: the quantized poles sit on the unit circle.
  const FixedPointSpec spec = Spec({8, 0}, {16, 8}, Rounding::kNearest);
  const ControllerExport e =
      MakeControllerExport({ExportLaw(500.0)}, kSeedFsHz, Discretization::kTustinPrewarp, 1, spec);
  ASSERT_FALSE(AnalyzeQuantization(e.cells[0].biquad, spec).stable);
  const nlohmann::json j = nlohmann::json::parse(ControllerExportJson(e));
  const nlohmann::json& q = j.at("cells")[0].at("quantization");
  EXPECT_FALSE(q.at("stable").get<bool>());
  EXPECT_TRUE(q.at("output_error_bound").is_null());
}

TEST(ExportTest, CHeaderCompilesAndRunsBitExactWithTheLibrary) {
  if (!HaveCCompiler()) GTEST_SKIP() << "no C compiler `cc` on PATH; the C header is not compiled";
  struct Case {
    const char* what;
    FixedPointSpec spec;
  };
  const Case cases[] = {
      {"default Q3.29 / 32.27, nearest", Spec({32, 29}, {32, 27}, Rounding::kNearest)},
      {"default Q3.29 / 32.27, truncate", Spec({32, 29}, {32, 27}, Rounding::kTruncate)},
      {"16-bit Q3.13 / 16.11, nearest", Spec({16, 13}, {16, 11}, Rounding::kNearest)},
      {"16-bit Q3.13 / 16.11, truncate", Spec({16, 13}, {16, 11}, Rounding::kTruncate)},
      {"int64 coefficients Q4.36 / 16.11, truncate", Spec({40, 36}, {16, 11}, Rounding::kTruncate)},
      {"int64 signals Q3.21 / 40.30, nearest", Spec({24, 21}, {40, 30}, Rounding::kNearest)},
      {"no coefficient fraction Q8.0 / 16.8, nearest", Spec({8, 0}, {16, 8}, Rounding::kNearest)},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    const ControllerExport e =
        MakeControllerExport(SevenLaws(), kSeedFsHz, Discretization::kTustinPrewarp, 1, c.spec);
    ExpectHeaderMatchesLibrary(e);
  }
}

TEST(ExportTest, CHeaderRejectsAFormatWhoseAccumulatorExceeds64Bits) {
  // 48-bit signals and 29 coefficient fraction bits: the state term alone is 2^(47 + 29).
  const FixedPointSpec spec = Spec({32, 29}, {48, 40}, Rounding::kNearest);
  const ControllerExport e =
      MakeControllerExport({ExportLaw(500.0)}, kSeedFsHz, Discretization::kTustinPrewarp, 1, spec);
  EXPECT_NO_THROW(ControllerExportJson(e));  // the library itself computes in 128 bits
  const std::string message = InvalidArgumentMessage([&] { ControllerExportCHeader(e); });
  EXPECT_NE(message.find("ControllerExportCHeader()"), std::string::npos) << message;
  EXPECT_NE(message.find("accumulator of cell C1"), std::string::npos) << message;
  EXPECT_NE(message.find("64 bits"), std::string::npos) << message;
  EXPECT_NE(message.find("coefficients (word 32, fraction 29)"), std::string::npos) << message;
  EXPECT_NE(message.find("signals (word 48, fraction 40)"), std::string::npos) << message;
  EXPECT_NE(message.find("use a shorter signal or coefficient word"), std::string::npos) << message;
}

// The documented bound (export.h), computed independently in 128 bits.
bool DocumentedBoundFits(const ControllerExport& e) {
  __extension__ typedef __int128 Int128;
  const FixedPointSpec& f = e.fixed;
  const Int128 x = static_cast<Int128>(1) << (f.signals.word - 1);
  const Int128 state = x << f.coefficients.fraction;
  const Int128 half = f.rounding == Rounding::kNearest && f.coefficients.fraction > 0
                          ? static_cast<Int128>(1) << (f.coefficients.fraction - 1)
                          : 0;
  for (const ExportedCell& cell : e.cells) {
    const BiquadFixed fixed(cell.biquad, f);
    const int64_t* q = fixed.integer_coefficients();
    const auto a = [&](int k) { return static_cast<Int128>(std::llabs(q[k])); };
    for (Int128 acc :
         {a(0) * x + state + half, (a(1) + a(3)) * x + state + half, (a(2) + a(4)) * x + half}) {
      if (acc > static_cast<Int128>(INT64_MAX)) return false;
    }
  }
  return true;
}

TEST(ExportTest, CHeaderAcceptsTheWidestSignalWordThatFitsAndNeverOverflowsThere) {
  // The seed cells at 500 Hz and 40 Hz in the default coefficient format; widen the signal word
  // (fraction = word − 5, the default's ±16 range) until the header refuses.
  const std::vector<control::ResonantLowPass> laws = {ExportLaw(500.0), ExportLaw(40.0)};
  int widest = 0;
  for (int word = 16; word <= 40; ++word) {
    const ControllerExport e =
        MakeControllerExport(laws, kSeedFsHz, Discretization::kTustinPrewarp, 1,
                             Spec({32, 29}, {word, word - 5}, Rounding::kNearest));
    bool accepted = true;
    try {
      ControllerExportCHeader(e);
    } catch (const std::invalid_argument&) {
      accepted = false;
    }
    EXPECT_EQ(accepted, DocumentedBoundFits(e)) << "signal word " << word;
    if (accepted) widest = word;
  }
  // The default 32-bit signals fit, with one bit to spare: the worst accumulator is
  // (|b1| + |a1|) 2^29 2^32 + 2^61 ≈ (0.33 + 1.84 + 1) 2^61 < 2^63 at 500 Hz.
  EXPECT_EQ(widest, 33);
  if (!HaveCCompiler()) GTEST_SKIP() << "no C compiler `cc` on PATH; the C header is not compiled";
  // At the widest word, full-scale inputs saturate the states; a signed overflow would abort the
  // driver (UBSan or -ftrapv).
  const ControllerExport e = MakeControllerExport(laws, kSeedFsHz, Discretization::kTustinPrewarp,
                                                  1, Spec({32, 29}, {33, 28}, Rounding::kNearest));
  ExpectHeaderMatchesLibrary(e, /*trap_overflow=*/true);
}

TEST(ExportTest, CHeaderIsValidForOneAndSevenCells) {
  for (size_t n : {size_t{1}, size_t{7}}) {
    std::vector<control::ResonantLowPass> laws = SevenLaws();
    laws.resize(n);
    const ControllerExport e = MakeControllerExport(laws, kSeedFsHz, Discretization::kTustinPrewarp,
                                                    1, FixedPointSpec{}, "bank.toml");
    const std::string h = ControllerExportCHeader(e);
    EXPECT_NE(h.find("#ifndef METABEAM_CONTROLLER_BANK_H"), std::string::npos);
    EXPECT_NE(h.find("#include <stdint.h>"), std::string::npos);
    EXPECT_NE(h.find(fmt::format("#define METABEAM_BANK_CELLS {}\n", n)), std::string::npos);
    EXPECT_NE(h.find("#define METABEAM_BANK_FS_HZ 10000.0\n"), std::string::npos);
    EXPECT_NE(h.find("#define METABEAM_BANK_DELAY_SAMPLES 1\n"), std::string::npos);
    EXPECT_NE(h.find("#define METABEAM_BANK_COEFF_FRACTION 29\n"), std::string::npos);
    EXPECT_NE(h.find("#define METABEAM_BANK_SIGNAL_FRACTION 27\n"), std::string::npos);
    EXPECT_NE(h.find("static const int32_t metabeam_bank_coeffs_q[METABEAM_BANK_CELLS][5]"),
              std::string::npos);
    EXPECT_NE(h.find("static inline int32_t metabeam_biquad_step_q(const int32_t q[5]"),
              std::string::npos);
    EXPECT_NE(h.find("tustin_prewarp"), std::string::npos);
    for (size_t i = 0; i < n; ++i) {
      EXPECT_NE(h.find(fmt::format("}}, /* C{} */", i + 1)), std::string::npos) << i;
    }
    EXPECT_EQ(h.find(fmt::format("/* C{} */", n + 1)), std::string::npos);
    if (!HaveCCompiler()) continue;
    const std::filesystem::path dir = ScratchDir("syntax");
    WriteFile(dir / "bank.h", h);
    WriteFile(dir / "driver.c",
              "#include \"bank.h\"\n#include \"bank.h\"\n"  // the include guard holds
              "int main(void) {\n"
              "  metabeam_bank_state state = {0};\n"
              "  double y[METABEAM_BANK_CELLS] = {0}, u[METABEAM_BANK_CELLS];\n"
              "  metabeam_bank_step(y, u, state.s);\n"
              "  return u[0] == 0.0 ? 0 : 1;\n"
              "}\n");
    EXPECT_EQ(CompileDriver(dir, false), "") << "n = " << n;
    std::filesystem::remove_all(dir);
  }
}

TEST(ExportTest, WideFormatsSelectSixtyFourBitTypes) {
  const ControllerExport e =
      MakeControllerExport({ExportLaw(500.0)}, kSeedFsHz, Discretization::kTustinPrewarp, 1,
                           Spec({40, 20}, {40, 12}, Rounding::kTruncate));
  const std::string h = ControllerExportCHeader(e);
  EXPECT_NE(h.find("static const int64_t metabeam_bank_coeffs_q"), std::string::npos);
  EXPECT_NE(h.find("static inline int64_t metabeam_biquad_step_q(const int64_t q[5]"),
            std::string::npos);
  EXPECT_NE(h.find("#define METABEAM_BANK_ROUNDING_NEAREST 0\n"), std::string::npos);
}

TEST(ExportTest, SourceTextAppearsInBothOutputsAndCannotEndTheComment) {
  const std::string source = "examples/seed.toml, run 3";
  const ControllerExport e =
      MakeControllerExport({ExportLaw(500.0), ExportLaw(40.0)}, kSeedFsHz,
                           Discretization::kTustinPrewarp, 1, FixedPointSpec{}, source);
  EXPECT_NE(ControllerExportJson(e).find("\"source\": \"" + source + "\""), std::string::npos);
  EXPECT_NE(ControllerExportCHeader(e).find("Source:         " + source + "\n"), std::string::npos);

  // Free text that would close the comment, open a nested one or form a trigraph.
  ControllerExport hostile = e;
  hostile.source =
      "a */ int broken; /* b ?"
      "?/\nsecond line \x01 \xc3";
  const std::string h = ControllerExportCHeader(hostile);
  const std::string comment = h.substr(0, h.find(" */\n"));
  EXPECT_EQ(comment.find("*/"), std::string::npos);
  EXPECT_EQ(comment.find("/*", 1), std::string::npos);
  EXPECT_EQ(comment.find("??"), std::string::npos);
  EXPECT_NE(comment.find("second line"), std::string::npos);
  // The JSON keeps the text, with the invalid UTF-8 byte replaced.
  const nlohmann::json j = nlohmann::json::parse(ControllerExportJson(hostile));
  EXPECT_EQ(j.at("source").get<std::string>().substr(0, 16), "a */ int broken;");
  if (!HaveCCompiler()) return;
  const std::filesystem::path dir = ScratchDir("hostile");
  WriteFile(dir / "bank.h", h);
  WriteFile(dir / "driver.c",
            "#include \"bank.h\"\nint main(void) { return METABEAM_BANK_CELLS - 2; }\n");
  EXPECT_EQ(CompileDriver(dir, false), "");
  std::filesystem::remove_all(dir);
}

TEST(ExportTest, InvalidInputIsRejectedNamingTheField) {
  const FixedPointSpec spec;
  EXPECT_NE(InvalidArgumentMessage([&] {
              MakeControllerExport({}, kSeedFsHz, Discretization::kTustinPrewarp, 1, spec);
            }).find("laws must not be empty"),
            std::string::npos);
  EXPECT_NE(InvalidArgumentMessage([&] {
              MakeControllerExport({ExportLaw(500.0)}, kSeedFsHz, Discretization::kTustinPrewarp,
                                   -1, spec);
            }).find("delay_samples must be >= 0; got -1"),
            std::string::npos);
  EXPECT_NE(InvalidArgumentMessage([&] {
              MakeControllerExport({ExportLaw(500.0)}, kSeedFsHz, Discretization::kTustinPrewarp, 1,
                                   Spec({32, 29}, {70, 27}, Rounding::kNearest));
            }).find("fixed.signals"),
            std::string::npos);
  // 7 V/V at 2.5 kHz gives b1 ≈ 6.4, beyond Q3.29's ±4.
  EXPECT_NE(InvalidArgumentMessage([&] {
              MakeControllerExport({ExportLaw(2500.0, 7.0)}, kSeedFsHz,
                                   Discretization::kTustinPrewarp, 1, spec);
            }).find("does not fit the coefficient format"),
            std::string::npos);
  ControllerExport empty;
  EXPECT_NE(
      InvalidArgumentMessage([&] { ControllerExportJson(empty); }).find("cells must not be empty"),
      std::string::npos);
  ControllerExport bad =
      MakeControllerExport({ExportLaw(500.0)}, kSeedFsHz, Discretization::kTustinPrewarp, 1, spec);
  bad.cells[0].biquad.a2 = std::nan("");
  EXPECT_NE(InvalidArgumentMessage([&] {
              ControllerExportCHeader(bad);
            }).find("ControllerExportCHeader(): cells[0].biquad.a2 must be finite"),
            std::string::npos);
  bad =
      MakeControllerExport({ExportLaw(500.0)}, kSeedFsHz, Discretization::kTustinPrewarp, 1, spec);
  bad.fs_hz = 0.0;
  EXPECT_NE(InvalidArgumentMessage([&] {
              ControllerExportJson(bad);
            }).find("ControllerExportJson(): fs_hz must be finite and > 0; got 0"),
            std::string::npos);
}

}  // namespace
}  // namespace metabeam::digital
