// Helpers for the tests (gtests and rostests) that compare run directories: whole files,
// episodes.csv without its wall clock, whether a run has finished, and a settings file's keys.
#pragma once

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/support/files.h"

namespace ntk_sac::test {

/// The whole file; support::FileError naming it if it is missing, so that two missing files never
/// compare equal.
inline std::string read_file(const std::filesystem::path& p) {
  return support::read_regular_file(p.string());
}

/// episodes.csv without its last column (wall_s), the one that differs between two equal runs.
inline std::string without_wall_time(const std::string& csv) {
  std::istringstream in(csv);
  std::string line, out;
  while (std::getline(in, line)) out += line.substr(0, line.rfind(',')) + "\n";
  return out;
}

/// Whether the run directory's checkpoint says its run is done.
inline bool run_finished(const std::filesystem::path& run) {
  if (!std::filesystem::exists(run / "checkpoint.safetensors")) return false;
  try {
    return nn::load_safetensors((run / "checkpoint.safetensors").string()).meta("loop.done") == "1";
  } catch (const std::exception&) {
    return false;  // being replaced right now
  }
}

/// A flat settings file's "key: value" lines, values without blanks and brackets.
inline std::vector<std::pair<std::string, std::string>> settings_of(const std::string& path) {
  std::vector<std::pair<std::string, std::string>> out;
  std::ifstream yaml(path);
  for (std::string line; std::getline(yaml, line);) {
    if (line.empty() || line[0] == '#') continue;
    const auto colon = line.find(':');
    std::string value = line.substr(colon + 1);
    value.erase(std::remove_if(value.begin(), value.end(),
                               [](char c) { return c == ' ' || c == '[' || c == ']'; }),
                value.end());
    out.emplace_back(line.substr(0, colon), value);
  }
  return out;
}

}  // namespace ntk_sac::test
