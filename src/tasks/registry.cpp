// The table of every task, and model lookup.
#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include "domains.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::tasks {

namespace {

using detail::TaskEntry;
using DomainTasks = std::vector<TaskEntry> (*)();

// One line per domain.
constexpr DomainTasks kDomains[] = {
    detail::acrobot_tasks,  detail::ball_in_cup_tasks, detail::cartpole_tasks, detail::finger_tasks,
    detail::pendulum_tasks, detail::reacher_tasks,     detail::cheetah_tasks,  detail::hopper_tasks,
    detail::humanoid_tasks, detail::quadruped_tasks,   detail::walker_tasks,
};

const std::vector<TaskEntry>& registry() {
  static const std::vector<TaskEntry> entries = [] {
    std::vector<TaskEntry> all;
    for (DomainTasks domain : kDomains) {
      for (TaskEntry& entry : domain()) all.push_back(std::move(entry));
    }
    std::sort(all.begin(), all.end(),
              [](const TaskEntry& a, const TaskEntry& b) { return a.spec.name < b.spec.name; });
    for (size_t i = 1; i < all.size(); ++i) {
      if (all[i].spec.name == all[i - 1].spec.name) {
        throw std::logic_error("task registered twice: " + all[i].spec.name);
      }
    }
    return all;
  }();
  return entries;
}

const TaskEntry& find_entry(const std::string& name) {
  const auto& entries = registry();
  auto it = std::lower_bound(
      entries.begin(), entries.end(), name,
      [](const TaskEntry& entry, const std::string& key) { return entry.spec.name < key; });
  if (it == entries.end() || it->spec.name != name) {
    std::string valid;
    for (const auto& entry : entries) valid += (valid.empty() ? "" : ", ") + entry.spec.name;
    throw std::invalid_argument("unknown task '" + name + "'; valid tasks: " + valid);
  }
  return *it;
}

}  // namespace

namespace {
// SplitMix64's finaliser: neighbouring (seed, episode) pairs give unrelated seeds.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
constexpr std::uint64_t kEpisodeStream = 0x657069736f6465ull, kPolicyStream = 0x706f6c696379ull;
}  // namespace

std::uint64_t episode_seed(std::uint64_t seed, std::uint64_t episode) {
  return mix(mix(seed ^ kEpisodeStream) + episode);
}

std::uint64_t random_policy_seed(std::uint64_t seed, std::uint64_t episode) {
  return mix(mix(seed ^ kPolicyStream) + episode);
}

std::vector<std::string> task_names() {
  std::vector<std::string> names;
  for (const auto& entry : registry()) names.push_back(entry.spec.name);
  return names;
}

bool is_task_name(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  for (char c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-') return false;
  return true;
}

std::vector<TaskSpec> task_specs() {
  std::vector<TaskSpec> specs;
  for (const auto& entry : registry()) specs.push_back(entry.spec);
  return specs;
}

TaskSpec task_spec(const std::string& name) { return find_entry(name).spec; }

std::unique_ptr<Task> make_task(const std::string& name, const TaskOptions& options) {
  const TaskEntry& entry = find_entry(name);
  std::unique_ptr<Task> task = entry.make(entry.spec, options);
  task->reset(0);
  return task;
}

std::string models_directory() {
  if (const char* dir = std::getenv("NTK_SAC_MODEL_DIR"); dir != nullptr && *dir != '\0') {
    return dir;
  }
#ifdef NTK_SAC_MODEL_DIR
  if (std::filesystem::is_directory(NTK_SAC_MODEL_DIR)) return NTK_SAC_MODEL_DIR;
#endif
#ifdef NTK_SAC_INSTALL_MODEL_DIR
  return NTK_SAC_INSTALL_MODEL_DIR;
#else
  return "models";
#endif
}

}  // namespace ntk_sac::tasks
