#pragma once
// Project files for the command-line tests, derived from the examples.

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

namespace metabeam::testing {

// What one run of the command-line tool gave.
struct Result {
  int code = -1;
  std::string out, err;
};

// The whole content of a file ("" if it cannot be read).
inline std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The project text `toml` with `targets_hz = [targets]` in its [analysis] table: the line that
// sets it replaced, or the key added as the table's first. A study's designs (each a search over
// gains with an eigenvalue solve per step) are most of a run's time; a test about files, signals
// or messages needs one target, not the default four.
inline std::string WithTargets(const std::string& toml, const std::string& targets) {
  const std::string header = "\n[analysis]\n";
  const size_t at = toml.find(header);
  if (at == std::string::npos) throw std::logic_error("the project has no [analysis] table");
  const size_t after = at + header.size();
  const std::string line = "targets_hz = [" + targets + "]\n";
  const size_t next_table = toml.find("\n[", after);
  const size_t key = toml.find("\ntargets_hz =", after - 1);
  if (key != std::string::npos && key < next_table) {
    const size_t end = toml.find('\n', key + 1);
    return toml.substr(0, key + 1) + line +
           (end == std::string::npos ? std::string() : toml.substr(end + 1));
  }
  return toml.substr(0, after) + line + toml.substr(after);
}

}  // namespace metabeam::testing
