// `ntk_sac tasks`, `ntk_sac rollout`, `ntk_sac render`: the task library from the command line.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "commands.h"
#include "ntk_sac/tasks/image.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::cli {
namespace {

using tasks::Task;
using tasks::TaskOptions;

// make_task with an unknown name is the user's mistake: report it as a usage error (exit 2).
std::unique_ptr<Task> make_task_or_usage_error(const std::string& name,
                                               const TaskOptions& options) {
  try {
    tasks::task_spec(name);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return tasks::make_task(name, options);
}

Eigen::VectorXf& random_action(std::mt19937_64& rng, Eigen::VectorXf& action) {
  std::uniform_real_distribution<float> uniform(-1.f, 1.f);
  for (int i = 0; i < action.size(); ++i) action[i] = uniform(rng);
  return action;
}

void add_tasks(CLI::App& app) {
  auto json = std::make_shared<bool>(false);
  CLI::App* sub = app.add_subcommand(
      "tasks", "List every task: observation/action dimensions, control timestep, episode length");
  sub->add_flag("--json", *json, "Print JSON instead of a table");
  sub->callback([json] {
    const auto specs = tasks::task_specs();
    if (*json) {
      nlohmann::json out = nlohmann::json::array();
      for (const auto& s : specs) {
        out.push_back({{"name", s.name},
                       {"model_file", s.model_file},
                       {"obs_dim", s.obs_dim},
                       {"action_dim", s.action_dim},
                       {"control_timestep", s.control_timestep},
                       {"physics_substeps", s.physics_substeps},
                       {"episode_steps", s.episode_steps},
                       {"camera", s.camera}});
      }
      std::printf("%s\n", out.dump(2).c_str());
      return;
    }
    std::printf("%-20s %4s %4s %8s %9s %8s  %s\n", "task", "obs", "act", "ctl_dt", "substeps",
                "episode", "camera");
    for (const auto& s : specs) {
      std::printf("%-20s %4d %4d %8.4f %9d %8d  %s\n", s.name.c_str(), s.obs_dim, s.action_dim,
                  s.control_timestep, s.physics_substeps, s.episode_steps, s.camera.c_str());
    }
    std::printf("models: %s\n", tasks::models_directory().c_str());
  });
}

struct RolloutArgs {
  std::string task;
  int episodes = 1;
  std::uint64_t seed = 0;
  int action_repeat = 1;
  bool json = false;
};

void add_rollout(CLI::App& app) {
  auto args = std::make_shared<RolloutArgs>();
  CLI::App* sub = app.add_subcommand(
      "rollout", "Returns of a uniform random policy (episode i is reset with seed S + i)");
  sub->add_option("--task", args->task, "Task name (see `ntk_sac tasks`)")->required();
  sub->add_option("--episodes", args->episodes, "Number of episodes")->check(CLI::PositiveNumber);
  sub->add_option("--seed", args->seed, "Seed of the first episode and of the random policy");
  sub->add_option("--action-repeat", args->action_repeat, "Control steps per agent step")
      ->check(CLI::PositiveNumber);
  sub->add_flag("--json", args->json, "Print JSON");
  sub->callback([args] {
    TaskOptions options;
    options.action_repeat = args->action_repeat;
    auto task = make_task_or_usage_error(args->task, options);
    std::mt19937_64 policy_rng(args->seed ^ 0x9e3779b97f4a7c15ULL);
    Eigen::VectorXf action(task->action_dim());
    std::vector<double> returns;
    std::vector<int> lengths;
    std::vector<bool> unstable;
    long total_steps = 0;
    const auto start = std::chrono::steady_clock::now();
    for (int e = 0; e < args->episodes; ++e) {
      task->reset(args->seed + static_cast<std::uint64_t>(e));
      double episode_return = 0;
      tasks::StepResult r;
      int steps = 0;
      while (!r.episode_over()) {
        r = task->step(random_action(policy_rng, action));
        episode_return += r.reward;
        ++steps;
      }
      returns.push_back(episode_return);
      lengths.push_back(steps);
      unstable.push_back(r.unstable);
      total_steps += steps;
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    double mean = 0;
    for (double g : returns) mean += g;
    mean /= returns.size();
    double var = 0;
    for (double g : returns) var += (g - mean) * (g - mean);
    const double std_dev = returns.size() > 1 ? std::sqrt(var / (returns.size() - 1)) : 0.0;
    const double steps_per_second = total_steps / seconds;
    if (args->json) {
      nlohmann::json out = {
          {"task", args->task}, {"seed", args->seed}, {"action_repeat", args->action_repeat},
          {"returns", returns}, {"lengths", lengths}, {"unstable", unstable},
          {"mean", mean},       {"std", std_dev},     {"agent_steps_per_second", steps_per_second}};
      std::printf("%s\n", out.dump(2).c_str());
      return;
    }
    for (size_t e = 0; e < returns.size(); ++e) {
      std::printf("episode %zu (seed %llu): return %.2f, %d steps%s\n", e,
                  static_cast<unsigned long long>(args->seed + e), returns[e], lengths[e],
                  unstable[e] ? " (UNSTABLE)" : "");
    }
    std::printf("%s random policy over %d episodes: mean %.2f, std %.2f (%.0f agent steps/s)\n",
                args->task.c_str(), args->episodes, mean, std_dev, steps_per_second);
  });
}

struct RenderArgs {
  std::string task;
  std::string out;
  int size = 84;
  int steps = 0;
  std::uint64_t seed = 0;
};

void add_render(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* sub = app.add_subcommand(
      "render", "Write a PNG of the task's camera after K random steps (headless EGL)");
  sub->add_option("--task", args->task, "Task name (see `ntk_sac tasks`)")->required();
  sub->add_option("--out", args->out, "Output PNG file")->required();
  sub->add_option("--size", args->size, "Image width and height in pixels")
      ->check(CLI::Range(1, 4096));
  sub->add_option("--steps", args->steps, "Random-policy steps before the frame")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--seed", args->seed, "Episode and policy seed");
  sub->callback([args] {
    auto task = make_task_or_usage_error(args->task, {});
    require_writable_output("render", "--out", args->out);
    task->reset(args->seed);
    std::mt19937_64 policy_rng(args->seed ^ 0x9e3779b97f4a7c15ULL);
    Eigen::VectorXf action(task->action_dim());
    int taken = 0;
    for (; taken < args->steps; ++taken) {
      if (task->step(random_action(policy_rng, action)).episode_over()) {
        ++taken;
        break;
      }
    }
    const auto start = std::chrono::steady_clock::now();
    const tasks::Image& image = task->render(args->size, args->size);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    tasks::write_png(args->out, image);
    std::printf(
        "wrote %s: %dx%d, camera '%s', after %d steps (first frame %.0f ms, context "
        "creation included)\n",
        args->out.c_str(), image.width, image.height, task->spec().camera.c_str(), taken, ms);
  });
}

}  // namespace

void add_task_commands(CLI::App& app) {
  add_tasks(app);
  add_rollout(app);
  add_render(app);
}

}  // namespace ntk_sac::cli
