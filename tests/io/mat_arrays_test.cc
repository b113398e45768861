#include "metabeam/io/mat_arrays.h"

#include <gtest/gtest.h>
#include <matio.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "metabeam/io/atomic_file.h"
#include "testing/temp_dir.h"

namespace metabeam::io {
namespace {

// A fresh folder per test and process.
struct ArraysDir : testing::TempDir {
  ArraysDir() : testing::TempDir("metabeam_mat_arrays") {}
};

TEST(MatArraysTest, StoresRealComplexAndTextVariablesAsGiven) {
  ArraysDir dir;
  MatArray real{"f_hz", {3, 1}, {1.0, 2.5, 1e-300}, {}, ""};
  // 2×1×2 complex, column-major: element (i, 0, k) at i + 2 k.
  MatArray cube{"G", {2, 1, 2}, {1.0, 2.0, 3.0, 4.0}, {-1.0, -2.0, -3.0, -4.0}, ""};
  MatArray text{"note", {}, {}, {}, "x7/x1 in dB"};
  WriteMatArrays({real, cube, text}, dir / "a.mat");
  EXPECT_EQ(dir.Entries(), 1);  // no temporary left
  mat_t* in = Mat_Open((dir / "a.mat").c_str(), MAT_ACC_RDONLY);
  ASSERT_NE(in, nullptr);
  matvar_t* f = Mat_VarRead(in, "f_hz");
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->rank, 2);
  EXPECT_EQ(f->dims[0], 3u);
  EXPECT_EQ(static_cast<const double*>(f->data)[2], 1e-300);
  Mat_VarFree(f);
  matvar_t* g = Mat_VarRead(in, "G");
  ASSERT_NE(g, nullptr);
  ASSERT_EQ(g->rank, 3);
  EXPECT_EQ(g->dims[2], 2u);
  ASSERT_TRUE(g->isComplex);
  const auto* split = static_cast<const mat_complex_split_t*>(g->data);
  EXPECT_EQ(static_cast<const double*>(split->Re)[3], 4.0);
  EXPECT_EQ(static_cast<const double*>(split->Im)[1], -2.0);
  Mat_VarFree(g);
  matvar_t* t = Mat_VarRead(in, "note");
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t->class_type, MAT_C_CHAR);
  EXPECT_EQ(t->dims[1], std::string("x7/x1 in dB").size());
  Mat_VarFree(t);
  Mat_Close(in);
}

TEST(MatArraysTest, RefusesBadNamesRepeatedNamesAndMismatchedValuesByName) {
  ArraysDir dir;
  const MatArray real{"f_hz", {3, 1}, {1.0, 2.5, 1e-300}, {}, ""};
  // Bad names, repeated names and values that do not fill the dimensions are refused by name,
  // and leave no file.
  auto refused = [&](const std::vector<MatArray>& arrays, const std::string& needle) {
    try {
      WriteMatArrays(arrays, dir / "b.mat");
      ADD_FAILURE() << needle;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(dir / "b.mat"));
  };
  refused({MatArray{"1x", {1, 1}, {1.0}, {}, ""}}, "'1x' is not a MATLAB variable name");
  refused({MatArray{"a b", {1, 1}, {1.0}, {}, ""}}, "'a b'");
  refused({real, real}, "'f_hz' appears twice");
  refused({MatArray{"x", {2, 2}, {1.0, 2.0, 3.0}, {}, ""}}, "variable 'x' needs");
  refused({MatArray{"x", {2, 1}, {1.0, 2.0}, {1.0}, ""}}, "imaginary 1");
}

TEST(MatArraysTest, ReplacesAnExistingFileAndLeavesItWhenRefused) {
  ArraysDir dir;
  WriteFileAtomically(dir / "a.mat", "old");
  WriteMatArrays({MatArray{"x", {1, 1}, {2.0}, {}, ""}}, dir / "a.mat");
  EXPECT_EQ(ReadFile(dir / "a.mat").substr(0, 19), "MATLAB 5.0 MAT-file");
  const std::string written = ReadFile(dir / "a.mat");
  EXPECT_THROW(WriteMatArrays({MatArray{"1x", {1, 1}, {1.0}, {}, ""}}, dir / "a.mat"),
               std::invalid_argument);
  EXPECT_EQ(ReadFile(dir / "a.mat"), written);
  EXPECT_EQ(dir.Entries(), 1);  // no temporary left
}

}  // namespace
}  // namespace metabeam::io
