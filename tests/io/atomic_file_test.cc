#include "metabeam/io/atomic_file.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "testing/temp_dir.h"

namespace metabeam::io {
namespace {

namespace fs = std::filesystem;

struct TempDir : testing::TempDir {
  TempDir() : testing::TempDir("metabeam_atomic") {}
};

// The message of what `write` throws as `Expected`, or "" (with a failure) if it throws nothing.
template <typename Expected, typename Write>
std::string MessageOf(Write write) {
  try {
    write();
  } catch (const Expected& e) {
    return e.what();
  }
  ADD_FAILURE() << "nothing was thrown";
  return "";
}

TEST(AtomicFileTest, WritesTheContentAndLeavesNoTemporary) {
  TempDir dir;
  constexpr char kBytes[] = "line 1\nbinary \0\xFF bytes\n";
  const std::string content(kBytes, sizeof kBytes - 1);  // the NUL inside is content too
  WriteFileAtomically(dir / "out.txt", content);
  EXPECT_EQ(ReadFile(dir / "out.txt"), content);
  EXPECT_EQ(dir.Entries(), 1);
  WriteFileAtomically(dir / "empty.txt", "");
  EXPECT_EQ(ReadFile(dir / "empty.txt"), "");
  EXPECT_EQ(dir.Entries(), 2);
}

TEST(AtomicFileTest, ReplacesAnExistingTarget) {
  TempDir dir;
  WriteFileAtomically(dir / "out.txt", "a first, longer content");
  WriteFileAtomically(dir / "out.txt", "second");
  EXPECT_EQ(ReadFile(dir / "out.txt"), "second");
  EXPECT_EQ(dir.Entries(), 1);
}

TEST(AtomicFileTest, AMissingFolderIsRefusedByPathAndOsError) {
  TempDir dir;
  const std::string path = dir / "missing/f.txt";
  const std::string what =
      MessageOf<std::invalid_argument>([&] { WriteFileAtomically(path, "x"); });
  EXPECT_NE(what.find("'" + path + "'"), std::string::npos) << what;
  EXPECT_NE(what.find("No such file or directory"), std::string::npos) << what;
  EXPECT_EQ(dir.Entries(), 0);
}

TEST(AtomicFileTest, ATargetThatIsAFolderIsRefusedAndKeptWithNoTemporaryLeft) {
  TempDir dir;
  fs::create_directories(dir.path() / "target");
  WriteFileAtomically(dir / "target/keep.txt", "old");
  const std::string path = dir / "target";
  const std::string what =
      MessageOf<std::invalid_argument>([&] { WriteFileAtomically(path, "x"); });
  EXPECT_NE(what.find("'" + path + "'"), std::string::npos) << what;
  EXPECT_NE(what.find("Is a directory"), std::string::npos) << what;
  EXPECT_TRUE(fs::is_directory(dir.path() / "target"));
  EXPECT_EQ(ReadFile(dir / "target/keep.txt"), "old");
  EXPECT_EQ(dir.Entries(), 1);
}

TEST(AtomicFileTest, AFailedWriteLeavesTheOldFileIntact) {
  TempDir dir;
  WriteFileAtomically(dir / "out.txt", "old");
  // A folder where the temporary file would go makes the write fail before the target is
  // touched.
  fs::create_directories(TemporaryPathFor(dir / "out.txt"));
  EXPECT_THROW(WriteFileAtomically(dir / "out.txt", "new"), std::invalid_argument);
  EXPECT_EQ(ReadFile(dir / "out.txt"), "old");
}

TEST(AtomicFileTest, TheTemporaryIsBesideTheTargetAndNamedAfterTheProcess) {
  const std::string tmp = TemporaryPathFor("/some/folder/out.mat");
  EXPECT_EQ(fs::path(tmp).parent_path(), fs::path("/some/folder"));
  EXPECT_EQ(tmp.rfind("/some/folder/out.mat.tmp-", 0), 0u) << tmp;
}

TEST(AtomicFileTest, CommitMovesACompleteTemporaryOverTheTarget) {
  TempDir dir;
  WriteFileAtomically(dir / "out.bin", "old");
  const std::string tmp = TemporaryPathFor(dir / "out.bin");
  {
    std::ofstream out(tmp, std::ios::binary);
    out << "written by another library";
  }
  CommitAtomically(tmp, dir / "out.bin");
  EXPECT_EQ(ReadFile(dir / "out.bin"), "written by another library");
  EXPECT_FALSE(fs::exists(tmp));
  EXPECT_EQ(dir.Entries(), 1);
}

TEST(AtomicFileTest, AFailedCommitRemovesTheTemporaryAndKeepsTheTarget) {
  TempDir dir;
  fs::create_directories(dir.path() / "target");
  const std::string tmp = dir / "t.tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    out << "new";
  }
  const std::string target = dir / "target";
  const std::string what = MessageOf<std::invalid_argument>([&] { CommitAtomically(tmp, target); });
  EXPECT_NE(what.find("'" + target + "'"), std::string::npos) << what;
  EXPECT_FALSE(fs::exists(tmp));
  EXPECT_TRUE(fs::is_directory(dir.path() / "target"));
  // A temporary that does not exist is a failure too, naming the target.
  const std::string missing =
      MessageOf<std::runtime_error>([&] { CommitAtomically(dir / "gone.tmp", dir / "out.bin"); });
  EXPECT_NE(missing.find("out.bin"), std::string::npos) << missing;
  EXPECT_FALSE(fs::exists(dir.path() / "out.bin"));
}

TEST(AtomicFileTest, ReadFileNamesAMissingFile) {
  TempDir dir;
  const std::string what = MessageOf<std::invalid_argument>([&] { ReadFile(dir / "none.txt"); });
  EXPECT_NE(what.find("none.txt"), std::string::npos) << what;
}

}  // namespace
}  // namespace metabeam::io
