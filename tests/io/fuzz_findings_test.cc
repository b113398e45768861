// Inputs that fuzzing found (docs/fuzzing.md, "Findings"): each is fed to its parser as the fuzz
// target fed it, and must be refused with a message that names the file and what is wrong. The
// inputs are kept in tests/data/fuzz_findings/; copies in the corpus are replayed by fuzz.replay.

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "metabeam/io/frf_mat.h"
#include "testing/errors.h"
#include "testing/temp_dir.h"

namespace metabeam::io {
namespace {

using metabeam::testing::InvalidArgumentMessage;
using metabeam::testing::TempDir;

std::string Finding(const std::string& name) {
  const std::string path = std::string(METABEAM_SOURCE_DIR) + "/tests/data/fuzz_findings/" + name;
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in) << "cannot read " << path;
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// The 512-byte user block that the mat73 target puts in front of its input
// (tests/fuzz/fuzz_mat73.cc).
std::string V73UserBlock() {
  std::string h(512, '\0');
  const char text[] = "MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: fuzz HDF5 schema 1.00 .";
  std::memset(h.data(), ' ', 116);
  std::memcpy(h.data(), text, sizeof(text) - 1);
  h[124] = 0x00;
  h[125] = 0x02;
  h[126] = 'I';
  h[127] = 'M';
  return h;
}

// Feeds the finding `name` to ReadFrfMat and DescribeFrfMat as the mat73 target fed it (behind
// its user block) and checks that both refuse it with a message holding the file's path and
// every one of `parts`.
void ExpectV73FindingRefused(const std::string& name, const std::vector<std::string>& parts) {
  const TempDir dir("metabeam_fuzz_findings");
  const std::string path = dir / "finding.mat";
  {
    std::ofstream out(path, std::ios::binary);
    out << V73UserBlock() << Finding(name);
  }
  for (const auto& read : {+[](const std::string& p) { (void)ReadFrfMat(p); },
                           +[](const std::string& p) { (void)DescribeFrfMat(p); }}) {
    const std::string message = InvalidArgumentMessage([&] { read(path); });
    EXPECT_NE(message.find(path), std::string::npos) << message;
    for (const std::string& part : parts) {
      EXPECT_NE(message.find(part), std::string::npos) << part << "\n" << message;
    }
  }
}

// A cell array of channel names whose string datatype was corrupted to 4 GiB per element: HDF5
// allocated that for H5Dread's conversion buffer when matio read the cell.
TEST(FuzzFindingsTest, Mat73ElementOfFourGibibytesInACellIsRefused) {
  ExpectV73FindingRefused("mat73-oom-hdf5-cell-read.h5", {"HDF5", "corrupted", "bytes"});
}

// A corrupted attribute message that HDF5 1.10.8's decoder reads past the end of its buffer on.
// Whether that read faults depends on the heap's layout: in the release build the child process
// that reads v7.3 files dies (SIGSEGV) and the message says so; under AddressSanitizer's
// allocator HDF5 reads on and reports an error. Either way the caller gets a message about the
// file, not a crash. (Not in the corpus: its replay reads in-process.)
TEST(FuzzFindingsTest, Mat73FileThatCrashesHdf5IsRefused) {
  ExpectV73FindingRefused("mat73-hdf5-attribute-decode-overflow.h5", {"HDF5", "corrupted"});
}

}  // namespace
}  // namespace metabeam::io
