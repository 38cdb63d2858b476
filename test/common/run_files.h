// Helpers for the tests (gtests and rostests) that compare run directories: whole files, the logs
// of two runs, whether a run has finished, and a settings file as options or node parameters.
#pragma once

#include <gtest/gtest.h>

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

/// A key of a flat settings file ("key: value" lines) and its value, without blanks and brackets.
struct Setting {
  std::string key, value;
  bool list = false;  // the value was in brackets: [16, 16] is "16,16"
};

inline std::vector<Setting> settings_of(const std::string& path) {
  std::vector<Setting> out;
  std::ifstream yaml(path);
  for (std::string line; std::getline(yaml, line);) {
    if (line.empty() || line[0] == '#') continue;
    const auto colon = line.find(':');
    std::string value = line.substr(colon + 1);
    const bool list = value.find('[') != std::string::npos;
    value.erase(std::remove_if(value.begin(), value.end(),
                               [](char c) { return c == ' ' || c == '[' || c == ']'; }),
                value.end());
    out.push_back({line.substr(0, colon), value, list});
  }
  return out;
}

/// The settings as options of `ntk_sac train`: " --batch-size 16 --hidden 16,16".
inline std::string as_options(const std::vector<Setting>& settings) {
  std::string options;
  for (Setting s : settings) {
    std::replace(s.key.begin(), s.key.end(), '_', '-');
    options += " --" + s.key + " " + s.value;
  }
  return options;
}

/// The settings as a node's private parameters: "_batch_size:=16", "_hidden:=[16,16]".
inline std::vector<std::string> as_params(const std::vector<Setting>& settings) {
  std::vector<std::string> params;
  for (const Setting& s : settings)
    params.push_back("_" + s.key + ":=" + (s.list ? "[" + s.value + "]" : s.value));
  return params;
}

/// Expects run directories `a` and `b` to hold the same run: eval.csv, train.csv and the files
/// `more` byte for byte, each with rows past its header, and episodes.csv but for its wall clock.
inline void expect_same_logs(const std::filesystem::path& a, const std::filesystem::path& b,
                             std::vector<std::string> more = {}) {
  more.insert(more.begin(), {"eval.csv", "train.csv"});
  for (const std::string& name : more) {
    const std::string text = read_file(a / name);
    EXPECT_GE(std::count(text.begin(), text.end(), '\n'), 2) << a / name << " has no rows";
    EXPECT_EQ(text, read_file(b / name)) << a << " and " << b << ": " << name;
  }
  EXPECT_EQ(without_wall_time(read_file(a / "episodes.csv")),
            without_wall_time(read_file(b / "episodes.csv")))
      << a << " and " << b << ": episodes.csv";
}

}  // namespace ntk_sac::test
