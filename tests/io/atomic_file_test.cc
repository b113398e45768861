#include "metabeam/io/atomic_file.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "testing/temp_dir.h"

namespace metabeam::io {
namespace {

namespace fs = std::filesystem;

struct AtomicDir : testing::TempDir {
  AtomicDir() : testing::TempDir("metabeam_atomic") {}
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
  AtomicDir dir;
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
  AtomicDir dir;
  WriteFileAtomically(dir / "out.txt", "a first, longer content");
  WriteFileAtomically(dir / "out.txt", "second");
  EXPECT_EQ(ReadFile(dir / "out.txt"), "second");
  EXPECT_EQ(dir.Entries(), 1);
}

TEST(AtomicFileTest, AMissingFolderIsRefusedByPathAndOsError) {
  AtomicDir dir;
  const std::string path = dir / "missing/f.txt";
  const std::string what =
      MessageOf<std::invalid_argument>([&] { WriteFileAtomically(path, "x"); });
  EXPECT_NE(what.find("'" + path + "'"), std::string::npos) << what;
  EXPECT_NE(what.find("No such file or directory"), std::string::npos) << what;
  EXPECT_EQ(dir.Entries(), 0);
}

TEST(AtomicFileTest, ATargetThatIsAFolderIsRefusedAndKeptWithNoTemporaryLeft) {
  AtomicDir dir;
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
  AtomicDir dir;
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
  AtomicDir dir;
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
  AtomicDir dir;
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
  AtomicDir dir;
  const std::string what = MessageOf<std::invalid_argument>([&] { ReadFile(dir / "none.txt"); });
  EXPECT_NE(what.find("none.txt"), std::string::npos) << what;
}

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// Turns input protection on for one test and restores the previous setting after it.
struct ProtectInputs {
  ProtectInputs() : previous(SetInputProtection(true)) {}
  ~ProtectInputs() { SetInputProtection(previous); }
  bool previous;
};

TEST(OutputTest, ACharacterDeviceIsWrittenThroughAndStaysADevice) {
  WriteFileAtomically("/dev/null", "discarded\n");
  WriteFileWith("/dev/null", [](const std::string& tmp) { std::ofstream(tmp) << "also"; });
  CheckOutputPath("/dev/null");
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
}

TEST(OutputTest, AFifoWithAReaderIsWrittenThroughAndStaysAFifo) {
  AtomicDir dir;
  const std::string fifo = dir / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // A reader that does not wait for a writer; the content fits the pipe's buffer.
  const int reader = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(reader, 0);
  WriteFileAtomically(fifo, "through the pipe");
  char buffer[64] = {};
  const ssize_t n = ::read(reader, buffer, sizeof buffer);
  ::close(reader);
  EXPECT_EQ(std::string(buffer, n > 0 ? static_cast<size_t>(n) : 0), "through the pipe");
  EXPECT_TRUE(fs::is_fifo(fifo));
  EXPECT_EQ(dir.Entries(), 1);
}

TEST(OutputTest, AFifoWithoutAReaderIsRefusedAtOnce) {
  AtomicDir dir;
  const std::string fifo = dir / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string what =
      MessageOf<std::invalid_argument>([&] { WriteFileAtomically(fifo, "nobody reads this"); });
  EXPECT_TRUE(Contains(what, "'" + fifo + "'")) << what;
  EXPECT_TRUE(Contains(what, "no process is reading it")) << what;
  EXPECT_TRUE(fs::is_fifo(fifo));
}

TEST(OutputTest, ASymbolicLinkIsFollowedAndStaysALink) {
  AtomicDir dir;
  fs::create_directories(dir.path() / "real");
  WriteFileAtomically(dir / "real/target.json", "old");
  fs::create_symlink(dir.path() / "real/target.json", dir.path() / "link.json");
  WriteFileAtomically(dir / "link.json", "new");
  EXPECT_TRUE(fs::is_symlink(dir.path() / "link.json"));
  EXPECT_EQ(ReadFile(dir / "real/target.json"), "new");
  // The temporary went beside the target and is gone.
  EXPECT_EQ(dir.Entries(), 2);
  int in_real = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path() / "real")) ++in_real;
  EXPECT_EQ(in_real, 1);
}

TEST(OutputTest, ADanglingSymbolicLinkIsRefusedAndNotCreated) {
  AtomicDir dir;
  fs::create_symlink(dir.path() / "nowhere/target.json", dir.path() / "link.json");
  const std::string what =
      MessageOf<std::invalid_argument>([&] { WriteFileAtomically(dir / "link.json", "x"); });
  EXPECT_TRUE(Contains(what, "'" + dir / "link.json" + "'")) << what;
  EXPECT_TRUE(Contains(what, "does not exist")) << what;
  EXPECT_THROW(CheckOutputPath(dir / "link.json"), std::invalid_argument);
  EXPECT_TRUE(fs::is_symlink(dir.path() / "link.json"));
  EXPECT_EQ(dir.Entries(), 1);
}

TEST(OutputTest, FoldersSocketsAndMissingFoldersAreRefusedByName) {
  AtomicDir dir;
  fs::create_directories(dir.path() / "folder");
  std::string what = MessageOf<std::invalid_argument>([&] { CheckOutputPath(dir / "folder"); });
  EXPECT_TRUE(Contains(what, "'" + dir / "folder" + "'")) << what;
  EXPECT_TRUE(Contains(what, "a folder")) << what;
  // A socket bound at a path.
  const std::string socket_path = dir / "s.sock";
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  ASSERT_LT(socket_path.size(), sizeof address.sun_path);
  std::copy(socket_path.begin(), socket_path.end(), address.sun_path);
  ASSERT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address), 0);
  what = MessageOf<std::invalid_argument>([&] { WriteFileAtomically(socket_path, "x"); });
  ::close(fd);
  EXPECT_TRUE(Contains(what, "a socket")) << what;
  EXPECT_TRUE(fs::is_socket(socket_path));
  // A file in a folder that does not exist is refused up front, and nothing is created.
  what = MessageOf<std::invalid_argument>([&] { CheckOutputPath(dir / "nodir/x.json"); });
  EXPECT_TRUE(Contains(what, "the folder '" + dir / "nodir" + "' does not exist")) << what;
  EXPECT_EQ(dir.Entries(), 2);
}

TEST(OutputTest, AnInputIsNeverOverwrittenThroughAnyName) {
  AtomicDir dir;
  const ProtectInputs protect;
  WriteFileAtomically(dir / "project.toml", "[plant]\n");
  fs::create_hard_link(dir.path() / "project.toml", dir.path() / "hard.toml");
  fs::create_symlink(dir.path() / "project.toml", dir.path() / "soft.toml");
  // Named to the check, through a hard and a symbolic link.
  for (const char* name : {"project.toml", "hard.toml", "soft.toml"}) {
    const std::string what = MessageOf<std::invalid_argument>(
        [&] { CheckOutputPath(dir / name, {dir / "project.toml"}); });
    EXPECT_TRUE(Contains(what, "the same file as the input '" + dir / "project.toml" + "'"))
        << what;
  }
  EXPECT_NO_THROW(CheckOutputPath(dir / "other.json", {dir / "project.toml"}));
  // Not named, but read: the writer refuses it by any name.
  EXPECT_EQ(ReadFile(dir / "project.toml"), "[plant]\n");
  EXPECT_THROW(WriteFileAtomically(dir / "soft.toml", "{}"), std::invalid_argument);
  EXPECT_THROW(WriteFileWith(dir / "hard.toml", [](const std::string&) {}), std::invalid_argument);
  EXPECT_EQ(ReadFile(dir / "project.toml"), "[plant]\n");
  EXPECT_TRUE(fs::is_symlink(dir.path() / "soft.toml"));
  EXPECT_EQ(fs::hard_link_count(dir.path() / "project.toml"), 2u);
}

TEST(OutputTest, AnOutputFolderIsCheckedBeforeItIsCreated) {
  AtomicDir dir;
  EXPECT_NO_THROW(CheckOutputFolder(dir / "a/b/c", {"x.csv"}));
  EXPECT_EQ(dir.Entries(), 0);  // the check creates nothing
  WriteFileAtomically(dir / "file", "x");
  const std::string what =
      MessageOf<std::invalid_argument>([&] { CheckOutputFolder(dir / "file/out"); });
  EXPECT_TRUE(Contains(what, "not a folder")) << what;
  // The files inside an existing folder are checked too.
  fs::create_directories(dir.path() / "out/x.csv");
  EXPECT_THROW(CheckOutputFolder(dir / "out", {"x.csv"}), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::io
