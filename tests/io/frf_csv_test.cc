#include "metabeam/io/frf_csv.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "metabeam/io/atomic_file.h"
#include "testing/errors.h"
#include "testing/frf_expect.h"

namespace metabeam::io {
namespace {

TEST(FrfCsvTest, WritesAHeaderWithChannelNamesAndRoundTrippingValues) {
  lti::FrequencyResponse G(lti::FrequencyGrid::FromHz(Eigen::Vector2d(1.0, 2.5)), 2, 1, {"Va1"},
                           {"Vs1", "w_tip"});
  G.Matrix(0)(0, 0) = {0.1, -0.2};
  G.Matrix(0)(1, 0) = {1.0 / 3.0, 0.0};
  G.Matrix(1)(0, 0) = {-1e-300, 5e12};
  G.Matrix(1)(1, 0) = {2.0, 3.0};
  const std::string text = FormatFrfCsv(G);
  std::istringstream in(text);
  std::string header, row0, row1;
  std::getline(in, header);
  std::getline(in, row0);
  std::getline(in, row1);
  EXPECT_EQ(header, "f_hz,re(Vs1/Va1),im(Vs1/Va1),re(w_tip/Va1),im(w_tip/Va1)");
  EXPECT_EQ(row0.substr(0, 2), "1,");
  double f, a, b, c, d;
  char comma;
  std::istringstream r0(row0);
  r0 >> f >> comma >> a >> comma >> b >> comma >> c >> comma >> d;
  EXPECT_EQ(c, 1.0 / 3.0);
  EXPECT_EQ(b, -0.2);
  std::istringstream r1(row1);
  r1 >> f >> comma >> a >> comma >> b;
  EXPECT_EQ(f, 2.5);
  EXPECT_EQ(a, -1e-300);
  EXPECT_EQ(b, 5e12);
}

// The matrix of the round trips: 2 outputs × 3 inputs on an uneven grid, every entry distinct
// and none a short decimal, with ids, units that need escaping and a name holding '/'.
FrfMatrix Sample() {
  FrfMatrix m;
  m.response = testing::SampleResponse("Vs1", "a/tip");
  m.response(4, 0, 1) = {4.9406564584124654e-324, -0.0};  // the smallest subnormal, and −0
  m.outputs = {{"Vs1", 101, 3, "V"}, {"a/tip", 102, -3, "m/s^2"}};
  m.inputs = {{"Va1", 1, 0, "V"}, {"Va2", 2, 0, "100% V"}, {"F", 7, 1, "N m"}};
  m.function = FunctionType::kTransmissibility;
  return m;
}

using testing::ExpectIdentical;

using testing::InvalidArgumentMessage;

// Parsing `text` as "x.csv" fails with a message holding every `part`.
void ExpectRefused(const std::string& text, std::initializer_list<const char*> parts) {
  const std::string message = InvalidArgumentMessage([&] { ParseFrfCsv(text, "x.csv"); });
  EXPECT_NE(message.find("x.csv"), std::string::npos) << message;
  for (const char* part : parts) {
    EXPECT_NE(message.find(part), std::string::npos) << "'" << part << "' in: " << message;
  }
}

TEST(FrfCsvTest, RoundTripsA2x3MatrixWithItsHeaderBitForBit) {
  const FrfMatrix m = Sample();
  const std::string text = FormatFrfCsv(m);
  ExpectIdentical(ParseFrfCsv(text, "sample"), m);
  std::istringstream in(text);
  std::string line;
  std::vector<std::string> lines;
  while (std::getline(in, line)) lines.push_back(line);
  ASSERT_EQ(lines.size(), 1u + 1 + 5 + 1 + 6);
  EXPECT_EQ(lines[0], "# metabeam frf csv v1");
  EXPECT_EQ(lines[1], "# function: transmissibility");
  EXPECT_EQ(lines[2], "# output: name=Vs1 node=101 direction=3 unit=V");
  EXPECT_EQ(lines[3], "# output: name=a/tip node=102 direction=-3 unit=m/s^2");
  EXPECT_EQ(lines[5], "# input: name=Va2 node=2 direction=0 unit=100%25%20V");
  EXPECT_EQ(lines[6], "# input: name=F node=7 direction=1 unit=N%20m");
  EXPECT_EQ(lines[7].substr(0, 43), "f_hz,re(Vs1/Va1),im(Vs1/Va1),re(Vs1/Va2),im");
  EXPECT_EQ(lines[8].substr(0, 4), "0.5,");
}

TEST(FrfCsvTest, ReadsTheHeaderlessLayoutOfTheResponseWriter) {
  const FrfMatrix m = Sample();
  lti::FrequencyResponse G(m.response.grid(), 2, 3, {"Va1", "Va2", "F"}, {"Vs1", "w_tip"});
  for (int k = 0; k < 6; ++k) G.Matrix(k) = m.response.Matrix(k);
  const FrfMatrix r = ParseFrfCsv(FormatFrfCsv(G), "old.csv");
  EXPECT_EQ(r.response.output_names(), G.output_names());
  EXPECT_EQ(r.response.input_names(), G.input_names());
  EXPECT_EQ(r.outputs[1].name, "w_tip");
  EXPECT_EQ(r.inputs[2].node, 0);
  EXPECT_EQ(r.inputs[2].unit, "");
  EXPECT_EQ(r.function, FunctionType::kFrf);
  for (int k = 0; k < 6; ++k) EXPECT_EQ(r.response.grid()[k], G.grid()[k]) << k;
  for (size_t e = 0; e < G.data().size(); ++e) EXPECT_EQ(r.response.data()[e], G.data()[e]) << e;
}

TEST(FrfCsvTest, AcceptsColumnsInAnyOrderCrlfSpacesAndABom) {
  const std::string text =
      "\xEF\xBB\xBF# exported by a spreadsheet\r\n"
      "\r\n"
      "f_hz, im(y/b) ,re(y/a),re(y/b),im(y/a)\r\n"
      "1, 4, 1, 3, 2\r\n"
      "+2.5,8,5,7,6\r\n"
      "\r\n";
  const FrfMatrix r = ParseFrfCsv(text, "sheet.csv");
  ASSERT_EQ(r.response.num_outputs(), 1);
  ASSERT_EQ(r.response.num_inputs(), 2);
  EXPECT_EQ(r.inputs[0].name, "b");  // order of appearance
  EXPECT_EQ(r.inputs[1].name, "a");
  EXPECT_EQ(r.response(0, 0, 0), std::complex<double>(3.0, 4.0));
  EXPECT_EQ(r.response(1, 0, 1), std::complex<double>(5.0, 6.0));
  EXPECT_EQ(r.response.grid().hz()[1], 2.5);
}

TEST(FrfCsvTest, AcceptsEveryBlankAroundFields) {
  // Space, tab, CR, VT and FF are the blanks of every reader.
  const FrfMatrix m = ParseFrfCsv("f_hz \t,\vre(y/u)\f,im(y/u)\r\n1\f,2\v, 3\t\n", "x.csv");
  ASSERT_EQ(m.response.num_frequencies(), 1);
  EXPECT_EQ(m.response(0, 0, 0), std::complex<double>(2.0, 3.0));
  EXPECT_EQ(m.outputs[0].name, "y");
}

TEST(FrfCsvTest, MessagesShowControlCharactersAndInvalidUtf8Escaped) {
  const std::string header = "f_hz,re(y/u),im(y/u)\n";
  ExpectRefused(header + "1,\x1B[2J,3\n", {"line 2, column 2", "'\\x1B[2J'"});
  ExpectRefused(header + "1,\xFF\xFE,3\n", {"line 2, column 2", "'\\xFF\\xFE'"});
  // Well-formed UTF-8 is shown as it is.
  ExpectRefused(header + "1,2,−3\n", {"line 2, column 3", "'−3'"});
}

TEST(FrfCsvTest, RefusesBadRowsNamingSourceLineAndColumn) {
  const std::string header = "f_hz,re(y/u),im(y/u)\n";
  ExpectRefused(header + "1,2,3\n2,abc,3\n", {"x.csv, line 3, column 2", "re(y/u)", "'abc'"});
  ExpectRefused(header + "1,2,3\n2,3\n", {"line 3", "2 fields; expected 3", "line 1"});
  ExpectRefused(header + "1,2,3,4\n", {"line 2", "4 fields"});
  ExpectRefused(header + "1,2,3\n1,2,3\n", {"line 3, column 1", "strictly increasing"});
  ExpectRefused(header + "2,2,3\n1,2,3\n", {"line 3, column 1", "1 follows 2"});
  ExpectRefused(header + "-1,2,3\n", {"line 2, column 1", ">= 0"});
  ExpectRefused(header + "1,nan,3\n", {"line 2, column 2", "finite", "'nan'"});
  ExpectRefused(header + "1,2,1e999\n", {"line 2, column 3", "range of a double"});
  ExpectRefused(header + "1,,3\n", {"line 2, column 2", "must be a number; got ''"});
  ExpectRefused(header, {"line 1", "no data rows"});
  ExpectRefused("", {"line 1", "no column header"});
  ExpectRefused("# only a comment\n", {"no column header"});
}

TEST(FrfCsvTest, RefusesBadColumnHeaders) {
  ExpectRefused("freq,re(y/u),im(y/u)\n1,2,3\n", {"line 1, column 1", "'f_hz'", "'freq'"});
  ExpectRefused("f_hz\n1\n", {"line 1", "no re(OUT/IN)"});
  ExpectRefused("f_hz,re(y/u),imag(y/u)\n1,2,3\n", {"line 1, column 3", "'imag(y/u)'"});
  ExpectRefused("f_hz,re(y/u),im(y/u\n1,2,3\n", {"column 3", "re(OUTPUT/INPUT)"});
  ExpectRefused("f_hz,re(yu),im(yu)\n1,2,3\n", {"column 2", "exactly one '/'"});
  ExpectRefused("f_hz,re(y/u),re(y/v),im(y/u)\n1,2,3,4\n",
                {"line 1, column 3", "re(y/v) has no matching im(y/v)"});
  ExpectRefused("f_hz,im(y/u)\n1,2\n", {"column 2", "im(y/u) has no matching re(y/u)"});
  ExpectRefused("f_hz,re(y/u),im(y/u),re(y/u)\n1,2,3,4\n", {"column 4", "repeats column 2"});
  // (y1, u1) and (y2, u2) leave (y1, u2) and (y2, u1) of the 2×2 matrix empty.
  ExpectRefused("f_hz,re(y1/u1),im(y1/u1),re(y2/u2),im(y2/u2)\n1,2,3,4,5\n",
                {"line 1", "re(y2/u1)", "full 2×2 matrix", "outputs (y1, y2)"});
}

TEST(FrfCsvTest, RefusesBadCommentHeaders) {
  const std::string cols = "f_hz,re(y/u),im(y/u)\n1,2,3\n";
  ExpectRefused("# metabeam frf csv v2\n" + cols, {"line 1", "'metabeam frf csv v2'"});
  ExpectRefused("# function: bode\n" + cols, {"line 1", "\"bode\"", "\"frf\""});
  ExpectRefused("# output: name=y node=x\n# input: name=u\n" + cols,
                {"line 1", "node must be an integer", "'x'"});
  ExpectRefused("# output: name=y direction=7\n# input: name=u\n" + cols,
                {"line 1", "direction must be an integer in -6…6"});
  ExpectRefused("# output: name=y colour=red\n# input: name=u\n" + cols,
                {"line 1", "'colour=red'"});
  ExpectRefused("# output: node=3\n# input: name=u\n" + cols, {"line 1", "name=… is missing"});
  ExpectRefused("# output: name=y unit=%4\n# input: name=u\n" + cols, {"line 1", "'%4'"});
  ExpectRefused("# output: name=y\n# output: name=y\n# input: name=u\n" + cols,
                {"line 2", "declared twice"});
  ExpectRefused("# output: name=y\n" + cols, {"line 1", "outputs but no inputs"});
  ExpectRefused("# output: name=y\n# input: name=v\n" + cols,
                {"line 3, column 2", "'re(y/u)'", "inputs v"});
}

TEST(FrfCsvTest, FormatRefusesNamesThatCannotBeColumns) {
  FrfMatrix m = Sample();
  m.outputs[0].name = "a,b";
  EXPECT_NE(InvalidArgumentMessage([&] { FormatFrfCsv(m); }).find("contains ','"),
            std::string::npos);
  m = Sample();
  m.inputs[1].name = "";
  EXPECT_NE(InvalidArgumentMessage([&] { FormatFrfCsv(m); }).find("is empty"), std::string::npos);
  m = Sample();
  m.inputs[1].name = " Va2";
  EXPECT_NE(InvalidArgumentMessage([&] { FormatFrfCsv(m); }).find("space"), std::string::npos);
  m = Sample();
  m.inputs[2].name = "Va1";
  EXPECT_NE(InvalidArgumentMessage([&] { FormatFrfCsv(m); }).find("repeats"), std::string::npos);
  // Outputs a and a/b with inputs b/c and c: re(a/b/c) could be (a, b/c) or (a/b, c).
  m = Sample();
  m.outputs[0].name = "a";
  m.outputs[1].name = "a/b";
  m.inputs[0].name = "b/c";
  m.inputs[1].name = "c";
  EXPECT_NE(InvalidArgumentMessage([&] { FormatFrfCsv(m); }).find("ambiguous"), std::string::npos);
  m = Sample();
  m.response(1, 1, 1) = {HUGE_VAL, 0.0};
  EXPECT_NE(InvalidArgumentMessage([&] { FormatFrfCsv(m); }).find("not finite"), std::string::npos);
}

TEST(FrfCsvTest, WritesAndReadsFiles) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / fmt::format("metabeam_frf_csv_{}", ::getpid());
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "m.csv").string();
  WriteFrfCsv(Sample(), path);
  ExpectIdentical(ReadFrfCsv(path), Sample());
  const std::string missing = (dir / "missing.csv").string();
  EXPECT_NE(InvalidArgumentMessage([&] { ReadFrfCsv(missing); }).find(missing), std::string::npos);
  WriteFileAtomically(path, "f_hz,re(y/u),im(y/u)\n1,2\n");
  EXPECT_NE(InvalidArgumentMessage([&] { ReadFrfCsv(path); }).find(path + ", line 2"),
            std::string::npos);
  std::filesystem::remove_all(dir);
}

// Each corrupted text parses (to a valid matrix) or is refused with std::invalid_argument
// naming the source; nothing else may happen.
TEST(FrfCsvTest, SurvivesTruncationsByteFlipsAndDeletedFields) {
  const std::string original = FormatFrfCsv(Sample());
  std::mt19937 rng(20240612u);
  int parsed = 0, refused = 0;
  const auto check = [&](const std::string& text, const std::string& label) {
    try {
      const FrfMatrix m = ParseFrfCsv(text, "fuzz.csv");
      EXPECT_NO_THROW(m.Validate()) << label;
      ++parsed;
    } catch (const std::invalid_argument& e) {
      ++refused;
      EXPECT_NE(std::string(e.what()).find("fuzz.csv"), std::string::npos) << label << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << label << ": not std::invalid_argument: " << e.what();
    }
  };
  for (int t = 0; t < 100; ++t) {
    const size_t at = original.size() * static_cast<size_t>(t) / 100 + rng() % 11;
    check(original.substr(0, at), fmt::format("truncated at {}", at));
  }
  for (int t = 0; t < 200; ++t) {
    std::string text = original;
    const size_t at = rng() % text.size();
    text[at] = static_cast<char>(text[at] ^ static_cast<char>(1 + rng() % 255));
    check(text, fmt::format("byte {} flipped", at));
  }
  for (int t = 0; t < 100; ++t) {
    // Delete one field: from a comma to the next comma or line end (or a whole comment token).
    std::string text = original;
    const size_t start = text.find(',', rng() % text.size());
    if (start == std::string::npos) continue;
    const size_t end = text.find_first_of(",\n", start + 1);
    text.erase(start, (end == std::string::npos ? text.size() : end) - start);
    check(text, fmt::format("field at {} deleted", start));
  }
  for (int t = 0; t < 50; ++t) {
    // Delete or duplicate one whole line.
    std::string text = original;
    const size_t start = text.rfind('\n', rng() % text.size());
    const size_t from = start == std::string::npos ? 0 : start + 1;
    const size_t end = text.find('\n', from);
    const std::string line = text.substr(from, end - from + 1);
    if (t % 2 == 0) {
      text.erase(from, line.size());
    } else {
      text.insert(from, line);
    }
    check(text, fmt::format("line at {} {}", from, t % 2 ? "duplicated" : "deleted"));
  }
  EXPECT_GT(refused, 100);
  EXPECT_GT(parsed, 10);  // flips inside values give other valid values
}

}  // namespace
}  // namespace metabeam::io
