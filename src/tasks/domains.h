// Private to the tasks library: each domain's table of tasks, collected by registry.cpp.
//
// Adding a domain: define `std::vector<TaskEntry> <domain>_tasks()` in src/tasks/<domain>.cpp,
// declare it below, and add it to kDomains in registry.cpp (one line). No static-initialiser
// self-registration: the linker drops unreferenced objects of a static library.
#pragma once

#include <memory>
#include <vector>

#include "ntk_sac/tasks/task.h"

namespace ntk_sac::tasks::detail {

using TaskFactory = std::unique_ptr<Task> (*)(const TaskSpec& spec, const TaskOptions& options);

struct TaskEntry {
  TaskSpec spec;
  TaskFactory make;
};

// Small DeepMind Control domains.
std::vector<TaskEntry> acrobot_tasks();
std::vector<TaskEntry> ball_in_cup_tasks();
std::vector<TaskEntry> cartpole_tasks();
std::vector<TaskEntry> finger_tasks();
std::vector<TaskEntry> pendulum_tasks();
std::vector<TaskEntry> reacher_tasks();
// Locomotion domains.
std::vector<TaskEntry> cheetah_tasks();
std::vector<TaskEntry> hopper_tasks();
std::vector<TaskEntry> humanoid_tasks();
std::vector<TaskEntry> quadruped_tasks();
std::vector<TaskEntry> walker_tasks();

}  // namespace ntk_sac::tasks::detail
