#include "ntk_sac/study/study.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

#include "ntk_sac/sac/settings.h"
#include "ntk_sac/support/atomic_file.h"
#include "ntk_sac/support/files.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::study {
namespace fs = std::filesystem;
namespace {

// Settings the study itself decides for every run.
const std::set<std::string> kStudySettings{"task", "seed", "steps", "out", "critic_init"};

struct Reader {
  std::string source;

  std::string where(const YAML::Node& node) const {
    return source + " line " + std::to_string(node.Mark().line + 1);
  }
  [[noreturn]] void fail(const YAML::Node& node, const std::string& what) const {
    throw std::invalid_argument(where(node) + ": " + what);
  }
  void require_map(const YAML::Node& node, const std::string& what) const {
    if (!node.IsMap()) fail(node, what + " must be a mapping");
  }
  std::string scalar(const YAML::Node& node, const std::string& key) const {
    if (node.IsScalar()) return node.Scalar();
    if (node.IsSequence()) {  // [256, 256] as the settings table's "256,256"
      std::string text;
      for (const auto& item : node) {
        if (!item.IsScalar()) fail(item, key + ": a list of values expected");
        text += (text.empty() ? "" : ",") + item.Scalar();
      }
      return text;
    }
    fail(node, key + ": a value expected");
  }
  template <typename T>
  T number(const YAML::Node& node, const std::string& key) const {
    try {
      return node.as<T>();
    } catch (const YAML::Exception&) {
      fail(node, key + ": '" + scalar(node, key) + "' is not a valid number");
    }
  }
  std::vector<std::string> list(const YAML::Node& node, const std::string& key) const {
    std::vector<std::string> out;
    if (node.IsScalar()) return {node.Scalar()};
    if (!node.IsSequence()) fail(node, key + ": a list expected");
    for (const auto& item : node) out.push_back(scalar(item, key));
    return out;
  }
};

// Checks each setting against the table (name and value), in a config of its own.
void check_settings(const Reader& r, const YAML::Node& node,
                    std::map<std::string, std::string>& out, const std::string& what) {
  r.require_map(node, what);
  for (const auto& kv : node) {
    const std::string key = kv.first.as<std::string>();
    if (key == "pretrain") continue;
    if (kStudySettings.count(key))
      r.fail(kv.first, what + ": '" + key + "' is decided by the study (tasks, seeds, steps)");
    try {
      const sac::Setting& s = sac::find_setting(key);
      if (s.name != key)
        r.fail(kv.first, "unknown setting '" + key + "' (did you mean " + s.name + "?)");
      sac::TrainConfig probe;
      s.set(probe, r.scalar(kv.second, key));
      out[key] = s.get(probe);  // normalised text
    } catch (const std::invalid_argument& e) {
      if (std::string(e.what()).find(" line ") != std::string::npos) throw;
      r.fail(kv.first, e.what());
    }
  }
}

Pretraining read_pretraining(const Reader& r, const YAML::Node& node) {
  Pretraining p;
  p.enabled = true;
  if (node.IsScalar() && (node.Scalar() == "true" || node.Scalar() == "yes")) return p;
  r.require_map(node, "pretrain");
  for (const auto& kv : node) {
    const std::string key = kv.first.as<std::string>();
    if (key == "episodes") {
      p.episodes = r.number<int>(kv.second, key);
    } else if (key == "epochs") {
      p.epochs = r.number<int>(kv.second, key);
    } else if (key == "batch") {
      p.batch = r.number<int>(kv.second, key);
    } else if (key == "num_u") {
      p.num_u = r.number<int>(kv.second, key);
    } else if (key == "a") {
      p.a = r.number<double>(kv.second, key);
    } else if (key == "b") {
      p.b = r.number<double>(kv.second, key);
    } else if (key == "mu") {
      p.mu = r.number<double>(kv.second, key);
    } else if (key == "lr") {
      p.lr = r.number<double>(kv.second, key);
    } else {
      r.fail(kv.first,
             "pretrain: unknown key '" + key + "' (episodes, epochs, batch, num_u, a, b, mu, lr)");
    }
  }
  if (p.episodes <= 0) r.fail(node, "pretrain: episodes must be positive");
  for (double v : {p.a, p.b, p.mu, p.lr})
    if (!(v >= 0) || !std::isfinite(v)) r.fail(node, "pretrain: a, b, mu and lr must be >= 0");
  for (int v : {p.epochs, p.batch, p.num_u})
    if (v < 0) r.fail(node, "pretrain: epochs, batch and num_u must be >= 0");
  return p;
}

// What makes a condition what it is, its name aside.
std::string signature(const Condition& c) {
  std::string s;
  for (const auto& [k, v] : c.settings) s += k + "=" + v + ";";
  return s + "pretrain=" + c.pretraining.describe();
}

std::string canonical(const StudyFile& study) {
  std::ostringstream s;
  s << "steps=" << study.steps << "\n";
  for (const auto& t : study.tasks) s << "task=" << t << "\n";
  for (auto seed : study.seeds) s << "seed=" << seed << "\n";
  for (const auto& c : study.conditions) s << c.name << ":" << signature(c) << "\n";
  return s.str();
}

std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

std::string Pretraining::describe() const {
  if (!enabled) return "none";
  std::string s = "episodes " + std::to_string(episodes);
  auto add = [&](const char* name, double v) {
    s += std::string(", ") + name + " " + (v == 0 ? std::string("preset") : format_number(v));
  };
  add("epochs", epochs);
  add("lr", lr);
  add("a", a);
  add("b", b);
  add("mu", mu);
  add("batch", batch);
  add("num_u", num_u);
  return s;
}

namespace {

StudyFile parse_study_yaml(const std::string& text, const std::string& source) {
  const Reader r{source};
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(source + ": " + e.what());
  }
  if (!root.IsMap()) throw std::invalid_argument(source + ": not a mapping");
  StudyFile study;
  study.text = text;
  YAML::Node conditions, thresholds, pairs;  // default nodes are defined: mark what was given
  bool has_conditions = false, has_thresholds = false, has_pairs = false;
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    const YAML::Node& v = kv.second;
    if (key == "name") {
      study.name = r.scalar(v, key);
    } else if (key == "tasks") {
      const auto known = tasks::task_names();
      for (const std::string& t : r.list(v, key)) {
        if (std::find(known.begin(), known.end(), t) == known.end())
          r.fail(v, "unknown task '" + t + "' (`ntk_sac tasks` lists them)");
        study.tasks.push_back(t);
      }
    } else if (key == "seeds") {
      if (v.IsScalar()) {  // a count: seeds 1..N
        const int n = r.number<int>(v, key);
        if (n <= 0) r.fail(v, "seeds: a positive count or a list of seeds");
        for (int s = 1; s <= n; ++s) study.seeds.push_back(std::uint64_t(s));
      } else if (v.IsSequence()) {
        for (const auto& item : v) study.seeds.push_back(r.number<std::uint64_t>(item, key));
      } else {
        r.fail(v, "seeds: a positive count or a list of seeds");
      }
    } else if (key == "steps") {
      study.steps = r.number<std::int64_t>(v, key);
      if (study.steps <= 0) r.fail(v, "steps must be positive");
    } else if (key == "settings") {
      check_settings(r, v, study.settings, "settings");
    } else if (key == "baseline") {
      study.baseline = r.scalar(v, key);
    } else if (key == "pairs") {
      pairs = v;
      has_pairs = true;
    } else if (key == "thresholds") {
      thresholds = v;
      has_thresholds = true;
    } else if (key == "conditions") {
      conditions = v;
      has_conditions = true;
    } else {
      r.fail(kv.first, "unknown key '" + key +
                           "' (name, tasks, seeds, steps, settings, conditions, baseline, "
                           "pairs, thresholds)");
    }
  }
  if (study.tasks.empty()) throw std::invalid_argument(source + ": no tasks");
  if (study.seeds.empty()) throw std::invalid_argument(source + ": no seeds");
  if (study.steps <= 0) throw std::invalid_argument(source + ": no steps");
  if (!has_conditions || !conditions.IsMap() || conditions.size() == 0)
    throw std::invalid_argument(source + ": no conditions (a mapping of named settings)");
  std::map<std::string, std::string> seen;  // signature -> condition
  for (const auto& kv : conditions) {
    Condition c;
    c.name = kv.first.as<std::string>();
    if (c.name.empty() || c.name.find_first_of("/ \t") != std::string::npos)
      r.fail(kv.first, "condition name '" + c.name + "' must be one word (it names directories)");
    c.settings = study.settings;
    if (!kv.second.IsNull()) {
      check_settings(r, kv.second, c.settings, "condition " + c.name);
      if (kv.second["pretrain"]) c.pretraining = read_pretraining(r, kv.second["pretrain"]);
    }
    const auto [it, fresh] = seen.emplace(signature(c), c.name);
    if (!fresh)
      r.fail(kv.first,
             "condition " + c.name + " differs from condition " + it->second + " only by its name");
    study.conditions.push_back(std::move(c));
  }
  if (study.baseline.empty()) study.baseline = study.conditions.front().name;
  const auto is_condition = [&](const std::string& name) {
    return std::any_of(study.conditions.begin(), study.conditions.end(),
                       [&](const Condition& c) { return c.name == name; });
  };
  if (!is_condition(study.baseline))
    throw std::invalid_argument(source + ": baseline '" + study.baseline + "' is no condition");
  if (has_pairs) {
    if (!pairs.IsSequence())
      r.fail(pairs, "pairs: a list of [condition, reference] pairs expected");
    for (const auto& item : pairs) {
      const auto names = r.list(item, "pairs");
      if (names.size() != 2 || names[0] == names[1])
        r.fail(item, "pairs: each pair is [condition, reference], two different conditions");
      for (const auto& n : names)
        if (!is_condition(n)) r.fail(item, "pairs: '" + n + "' is no condition");
      study.pairs.emplace_back(names[0], names[1]);
    }
  }
  if (has_thresholds) {
    r.require_map(thresholds, "thresholds");
    for (const auto& kv : thresholds) {
      const std::string task = kv.first.as<std::string>();
      if (std::find(study.tasks.begin(), study.tasks.end(), task) == study.tasks.end())
        r.fail(kv.first, "thresholds: '" + task + "' is not a task of the study");
      study.thresholds[task] = r.number<double>(kv.second, task);
    }
  }
  // Every run's settings must make a valid run (e.g. log_std_min below log_std_max).
  for (const Run& run : expand(study, "/study")) {
    try {
      run.config.validate();
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(source + ": condition " + run.condition + ": " + e.what());
    }
  }
  return study;
}

}  // namespace

StudyFile parse_study(const std::string& text, const std::string& source) {
  try {
    return parse_study_yaml(text, source);
  } catch (const YAML::Exception& e) {  // a shape the reader did not expect: a key that is a list
    throw std::invalid_argument(source + ": " + e.what());
  }
}

StudyFile load_study(const std::string& path) {
  try {
    return parse_study(support::read_regular_file(path, 1 << 20), path);
  } catch (const support::FileError& e) {
    throw std::invalid_argument(std::string("cannot read study file: ") + e.what());
  }
}

std::vector<Run> expand(const StudyFile& study, const std::string& dir) {
  std::vector<Run> runs;
  // Seed by seed: a study stopped early holds whole pairs (every condition of its first seeds).
  for (const std::string& task : study.tasks)
    for (std::uint64_t seed : study.seeds)
      for (const Condition& c : study.conditions) {
        Run run;
        run.task = task;
        run.condition = c.name;
        run.seed = seed;
        run.id = task + "/" + c.name + "/seed" + std::to_string(seed);
        run.pretraining = c.pretraining;
        sac::TrainConfig& config = run.config;
        for (const auto& [name, value] : c.settings) sac::find_setting(name).set(config, value);
        config.task = task;
        config.seed = seed;
        config.steps = study.steps;
        config.out = (fs::path(dir) / run.id / "train").string();
        sac::resolve_fourier_scales(config);  // runs and their commands carry numbers
        runs.push_back(std::move(run));
      }
  return runs;
}

void claim_directory(const StudyFile& study, const std::string& dir) {
  const fs::path recorded = fs::path(dir) / "study.yaml";
  if (fs::exists(recorded)) {
    const StudyFile before = load_study(recorded.string());
    if (canonical(before) != canonical(study))
      throw std::invalid_argument("'" + dir +
                                  "' holds runs of another study (its study.yaml differs in "
                                  "tasks, seeds, steps or conditions); use another directory");
    return;
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw std::invalid_argument("cannot create study directory '" + dir + "'");
  support::write_file_atomically(recorded.string(), study.text);
}

}  // namespace ntk_sac::study
