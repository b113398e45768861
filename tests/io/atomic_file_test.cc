#include "metabeam/io/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace metabeam::io {
namespace {

namespace fs = std::filesystem;

TEST(AtomicFileTest, WritesReplacesAndLeavesNoTemporary) {
  const fs::path dir = fs::temp_directory_path() / "metabeam_atomic_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string path = (dir / "out.txt").string();
  WriteFileAtomically(path, "first");
  WriteFileAtomically(path, "second");
  EXPECT_EQ(ReadFile(path), "second");
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++entries;
  EXPECT_EQ(entries, 1);
  fs::remove_all(dir);
}

TEST(AtomicFileTest, FailureThrowsAndKeepsTheOldContent) {
  const fs::path dir = fs::temp_directory_path() / "metabeam_atomic_fail";
  fs::remove_all(dir);
  fs::create_directories(dir / "target");  // a directory cannot be replaced by a file
  EXPECT_THROW(WriteFileAtomically((dir / "target").string(), "x"), std::invalid_argument);
  EXPECT_TRUE(fs::is_directory(dir / "target"));
  EXPECT_THROW(WriteFileAtomically((dir / "missing" / "f.txt").string(), "x"),
               std::invalid_argument);
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++entries;
  EXPECT_EQ(entries, 1);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace metabeam::io
