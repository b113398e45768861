#include "metabeam/io/input.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "metabeam/io/frf_file.h"
#include "metabeam/io/plant_json.h"
#include "metabeam/io/project.h"
#include "metabeam/io/uff58.h"
#include "testing/temp_dir.h"

namespace metabeam::io {
namespace {

namespace fs = std::filesystem;

struct InputDir : testing::TempDir {
  InputDir() : testing::TempDir("metabeam_input") {}
};

template <typename Read>
std::string InputMessageOf(Read read) {
  try {
    read();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  ADD_FAILURE() << "nothing was thrown";
  return "";
}

bool InputContains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(InputTest, DevicesFifosAndFoldersAreRefusedWithoutReading) {
  InputDir dir;
  const std::string fifo = dir / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // None of these returns on its own if it is read: /dev/zero never ends, a FIFO without a
  // writer blocks.
  std::string what = InputMessageOf([&] { ReadFile("/dev/zero"); });
  EXPECT_TRUE(InputContains(what, "'/dev/zero'")) << what;
  EXPECT_TRUE(InputContains(what, "a character device")) << what;
  what = InputMessageOf([&] { ReadFile(fifo); });
  EXPECT_TRUE(InputContains(what, "'" + fifo + "'")) << what;
  EXPECT_TRUE(InputContains(what, "a FIFO")) << what;
  what = InputMessageOf([&] { ReadFile(dir.path().string()); });
  EXPECT_TRUE(InputContains(what, "a folder")) << what;
  EXPECT_THROW(CheckInputFile("/dev/urandom", kMaxFrfFileBytes), std::invalid_argument);
}

TEST(InputTest, EveryReaderRefusesADevice) {
  InputDir dir;
  for (const auto& read : std::vector<std::function<void()>>{
           [] { ReadProject("/dev/zero"); }, [] { ReadPlantJson("/dev/zero"); },
           [] { ReadUff58("/dev/zero"); },
           [&] {
             fs::create_symlink("/dev/zero", dir.path() / "zero.mat");
             ReadFrfFile(dir / "zero.mat", nullptr);
           },
           [&] {
             fs::create_symlink("/dev/zero", dir.path() / "zero.csv");
             ReadFrfFile(dir / "zero.csv", nullptr);
           }}) {
    const std::string what = InputMessageOf(read);
    EXPECT_TRUE(InputContains(what, "a character device")) << what;
  }
}

TEST(InputTest, AFileLargerThanTheCapIsRefusedNamingItsSizeAndTheCap) {
  InputDir dir;
  const std::string big = dir / "big.toml";
  std::ofstream(big) << "0123456789A";  // 11 bytes
  const std::string what = InputMessageOf([&] { ReadFile(big, 10); });
  EXPECT_TRUE(InputContains(what, big)) << what;
  EXPECT_TRUE(InputContains(what, "11 bytes")) << what;
  EXPECT_TRUE(InputContains(what, "10-byte")) << what;
  EXPECT_EQ(ReadFile(big, 11), "0123456789A");
}

TEST(InputTest, EveryFileReadIsRecordedByDeviceAndInode) {
  InputDir dir;
  std::ofstream(dir / "a.txt") << "a";
  fs::create_hard_link(dir.path() / "a.txt", dir.path() / "b.txt");
  struct stat st {};
  ASSERT_EQ(::stat((dir / "a.txt").c_str(), &st), 0);
  ReadFile(dir / "b.txt");
  const std::optional<InputFile> found = FindInput(st.st_dev, st.st_ino);
  ASSERT_TRUE(found.has_value());
  EXPECT_EQ(found->path, dir / "b.txt");
}

}  // namespace
}  // namespace metabeam::io
