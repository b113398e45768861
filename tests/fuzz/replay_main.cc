// Replays fuzz inputs without libFuzzer: calls a target's LLVMFuzzerTestOneInput on every file
// of the folders (or files) given on the command line, in name order. Built with the compiler
// and flags of the tree, so under the asan preset the corpora run with AddressSanitizer and
// UBSan. Exits 1 naming the input if an exception escapes the target, 2 on a usage error; a
// crash or a sanitizer report names the input on stderr before the process dies.

#include <algorithm>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz_target.h"

#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(undefined_behavior_sanitizer)
#define METABEAM_REPLAY_SANITIZED 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define METABEAM_REPLAY_SANITIZED 1
#endif
#ifdef METABEAM_REPLAY_SANITIZED
#include <sanitizer/common_interface_defs.h>
#endif

namespace {

// The input being replayed, for the messages of a dying process (a fixed buffer: a signal
// handler must not allocate).
char g_current[4096] = "";

void SayCurrentInput() {
  const char prefix[] = "replay: the input that failed is ";
  (void)!std::fwrite(prefix, 1, sizeof(prefix) - 1, stderr);
  (void)!std::fwrite(g_current, 1, std::strlen(g_current), stderr);
  (void)!std::fwrite("\n", 1, 1, stderr);
}

extern "C" void OnFatalSignal(int sig) {
  SayCurrentInput();
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

std::vector<std::filesystem::path> Inputs(int argc, char** argv) {
  std::vector<std::filesystem::path> inputs;
  for (int i = 1; i < argc; ++i) {
    const std::filesystem::path arg(argv[i]);
    if (std::filesystem::is_directory(arg)) {
      std::vector<std::filesystem::path> files;
      for (const auto& entry : std::filesystem::directory_iterator(arg)) {
        if (entry.is_regular_file()) files.push_back(entry.path());
      }
      std::sort(files.begin(), files.end());
      inputs.insert(inputs.end(), files.begin(), files.end());
    } else if (std::filesystem::is_regular_file(arg)) {
      inputs.push_back(arg);
    } else {
      std::fprintf(stderr, "replay: '%s' is neither a file nor a folder\n", argv[i]);
      std::exit(2);
    }
  }
  return inputs;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s FOLDER_OR_FILE...\n", argv[0]);
    return 2;
  }
  const std::vector<std::filesystem::path> inputs = Inputs(argc, argv);
  if (inputs.empty()) {
    std::fprintf(stderr, "replay: no inputs in the folders given\n");
    return 2;
  }
#ifdef METABEAM_REPLAY_SANITIZED
  __sanitizer_set_death_callback(SayCurrentInput);
#else
  for (int sig : {SIGSEGV, SIGABRT, SIGFPE, SIGILL, SIGBUS}) std::signal(sig, OnFatalSignal);
#endif
  for (const std::filesystem::path& path : inputs) {
    std::snprintf(g_current, sizeof(g_current), "%s", path.c_str());
    std::ifstream in(path, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (!in.good() && !in.eof()) {
      std::fprintf(stderr, "replay: cannot read '%s'\n", path.c_str());
      return 2;
    }
    try {
      LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "replay: '%s' let an exception escape: %s\n", path.c_str(), e.what());
      return 1;
    } catch (...) {
      std::fprintf(stderr, "replay: '%s' let a non-standard exception escape\n", path.c_str());
      return 1;
    }
  }
  std::printf("replayed %zu inputs\n", inputs.size());
  return 0;
}
