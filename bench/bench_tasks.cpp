// Environment cost against its physics: for every task, agent steps/s of Task::step next to the
// raw rate of the same model doing the same mj_step substeps with the same kind of controls, and
// 84x84 rendering FPS. Ends with a summary table (ratio = env step time / raw substeps time; the
// target is <= 1.1: the task layer costs at most 10% over its physics), from CPU time per
// iteration. Resets are excluded from both timings.
//   bench_tasks [--benchmark_filter=cartpole] [--benchmark_repetitions=3]  (medians are used)
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "ntk_sac/tasks/task.h"

namespace {

using ntk_sac::tasks::make_task;
using ntk_sac::tasks::Task;

std::vector<Eigen::VectorXf> random_actions(int dim, int count) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<Eigen::VectorXf> actions(count, Eigen::VectorXf(dim));
  for (auto& a : actions) {
    for (int i = 0; i < dim; ++i) a[i] = u(rng);
  }
  return actions;
}

constexpr int kActions = 4096;

void env_step(benchmark::State& state, const std::string& name) {
  auto task = make_task(name);
  const auto actions = random_actions(task->action_dim(), kActions);
  std::uint64_t seed = 0;
  size_t i = 0;
  for (auto _ : state) {
    if (task->step(actions[i++ % kActions]).episode_over()) {
      state.PauseTiming();
      task->reset(++seed);
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(state.iterations());
}

void raw_step(benchmark::State& state, const std::string& name) {
  auto task = make_task(name);
  const mjModel* m = task->model();
  mjData* d = task->data();
  const int substeps = task->spec().physics_substeps;
  const auto actions = random_actions(task->action_dim(), kActions);
  std::vector<Eigen::VectorXd> ctrls(kActions, Eigen::VectorXd(m->nu));
  for (int k = 0; k < kActions; ++k) {
    const Eigen::VectorXd a = actions[k].cast<double>();
    Task::map_action(m, a.data(), ctrls[k].data());
  }
  std::uint64_t seed = 0;
  size_t i = 0;
  int steps_in_episode = 0;
  for (auto _ : state) {
    mju_copy(d->ctrl, ctrls[i++ % kActions].data(), m->nu);
    for (int s = 0; s < substeps; ++s) mj_step(m, d);
    if (++steps_in_episode == task->spec().episode_steps) {
      state.PauseTiming();
      task->reset(++seed);
      steps_in_episode = 0;
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(state.iterations());
}

void render(benchmark::State& state, const std::string& name) {
  auto task = make_task(name);
  const auto actions = random_actions(task->action_dim(), kActions);
  task->render(84, 84);  // the context is created once, outside the timing
  size_t i = 0;
  for (auto _ : state) {
    state.PauseTiming();
    if (task->step(actions[i++ % kActions]).episode_over()) task->reset();
    state.ResumeTiming();
    benchmark::DoNotOptimize(task->render(84, 84).rgb.data());
  }
  state.SetItemsProcessed(state.iterations());
}

// Forwards to the console and keeps CPU seconds per iteration by name (the median if repeated).
class SummaryReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      if (run.error_occurred || run.iterations == 0) continue;
      const bool median = run.run_type == Run::RT_Aggregate && run.aggregate_name == "median";
      if (run.run_type == Run::RT_Aggregate && !median) continue;
      const std::string name = run.run_name.function_name;
      if (median || seconds_.count(name) == 0) {
        // CPU time: the machines are shared, and wall time counts other processes' turns.
        seconds_[name] = run.cpu_accumulated_time / static_cast<double>(run.iterations);
      }
    }
  }
  double seconds(const std::string& name) const {
    auto it = seconds_.find(name);
    return it == seconds_.end() ? 0 : it->second;
  }

 private:
  std::map<std::string, double> seconds_;
};

}  // namespace

int main(int argc, char** argv) {
  const auto names = ntk_sac::tasks::task_names();
  for (const auto& name : names) {
    benchmark::RegisterBenchmark(("env_step/" + name).c_str(), env_step, name);
    benchmark::RegisterBenchmark(("raw_mj_step/" + name).c_str(), raw_step, name);
    benchmark::RegisterBenchmark(("render84/" + name).c_str(), render, name)
        ->Unit(benchmark::kMicrosecond);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  SummaryReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();

  std::printf("\n%-20s %9s %14s %16s %7s %11s\n", "task", "substeps", "env steps/s",
              "raw ctl steps/s", "ratio", "render FPS");
  for (const auto& name : names) {
    const double env = reporter.seconds("env_step/" + name);
    const double raw = reporter.seconds("raw_mj_step/" + name);
    const double frame = reporter.seconds("render84/" + name);
    if (env == 0 && raw == 0 && frame == 0) continue;
    std::printf("%-20s %9d %14.0f %16.0f %7.3f %11.0f\n", name.c_str(),
                ntk_sac::tasks::task_spec(name).physics_substeps, env > 0 ? 1 / env : 0,
                raw > 0 ? 1 / raw : 0, raw > 0 ? env / raw : 0, frame > 0 ? 1 / frame : 0);
  }
  return 0;
}
