// Hot loops allocate nothing after warm-up: a SAC update (critic, actor, temperature, target), and
// a step of the training loop between its log rows. Every malloc of the process is counted
// (ntk_sac_allocation_counter), Eigen's and OpenBLAS's included. The update is measured at the
// paper's size (1024 x 2, batch 1024): OpenBLAS 0.3.21's small-matrix kernels (products of up to
// 10^6 multiply-adds, e.g. a first layer's input gradient at batch 256) allocate inside OpenBLAS
// on every call (docs/sac.md).
#include <gtest/gtest.h>

#include <random>

#include "ntk_sac/nn/blas.h"
#include "ntk_sac/sac/agent.h"
#include "ntk_sac/sac/training_loop.h"
#include "ntk_sac/support/allocation_counter.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::sac {
namespace {

TEST(SacAllocations, NoneInAnUpdateAfterWarmUp) {
  for (const auto activation : {nn::ActivationKind::kReLU, nn::ActivationKind::kTanh}) {
    SacConfig config;
    config.hidden = {1024, 1024};
    config.activation = activation;
    config.batch_size = 1024;
    config.num_seed_steps = 0;
    config.replay_capacity = 1000;
    SacAgent agent(5, 2, config, 7);
    nn::set_num_threads(2);
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<float> unit(-1, 1);
    float obs[5], next[5], action[2];
    for (int i = 0; i < 1200; ++i) {
      for (float& x : obs) x = unit(rng);
      for (float& x : next) x = unit(rng);
      agent.explore(obs, i, action);
      agent.observe(obs, action, unit(rng), next, false);
    }
    UpdateStats stats;
    for (int step = 0; step < 4; ++step) agent.update(step, &stats);  // warm-up: every path
    const auto updates = support::allocations_during([&] {
      for (int step = 4; step < 8; ++step) agent.update(step, &stats);
    });
    EXPECT_EQ(updates, 0u) << nn::to_string(activation);
    const auto explore = support::allocations_during([&] {
      for (int step = 4; step < 24; ++step) agent.explore(obs, step, action);
    });
    EXPECT_EQ(explore, 0u) << nn::to_string(activation);
    const auto observe = support::allocations_during([&] {
      for (int step = 4; step < 24; ++step) agent.observe(obs, action, 0.5f, next, false);
    });
    EXPECT_EQ(observe, 0u) << nn::to_string(activation);
    EXPECT_TRUE(stats.actor_updated || stats.target_updated);
    EXPECT_TRUE(std::isfinite(stats.critic_loss));
  }
}

// The loop's own bookkeeping (seed steps: no updates), through episode ends and resets.
TEST(SacAllocations, NoneInATrainingLoopStepBetweenLogRows) {
  TrainConfig config;
  config.task = "cartpole_swingup";
  config.steps = 100000;
  config.log_every = 100000;  // no row in the measured steps
  config.eval_episodes = 0;
  config.threads = 1;
  config.sac.hidden = {32, 32};
  config.sac.batch_size = 16;
  config.sac.num_seed_steps = 100000;
  config.sac.replay_capacity = 5000;
  auto task = tasks::make_task(config.task);
  TrainingLoop loop(config, shape_of(*task, config.task, 1));  // no out: no files
  Eigen::VectorXf action(task->action_dim());
  ASSERT_EQ(loop.begin(), TrainingLoop::Request::kReset);
  task->reset(loop.episode_seed());
  EnvStep first;
  first.first = true;
  first.observation = task->observation().data();
  auto request = loop.on_step(first);
  auto step = [&] {
    if (request == TrainingLoop::Request::kReset) {
      task->reset(loop.episode_seed());
      request = loop.on_step(first);
    }
    ASSERT_EQ(request, TrainingLoop::Request::kAct);
    loop.learn();
    std::copy(loop.action(), loop.action() + action.size(), action.data());
    const tasks::StepResult r = task->step(action);
    EnvStep s;
    s.observation = task->observation().data();
    s.reward = r.reward;
    s.episode_over = r.episode_over();
    request = loop.on_step(s);
  };
  for (int i = 0; i < 1500; ++i) step();  // the first episode's end and the second's start
  const auto n = support::allocations_during([&] {
    for (int i = 0; i < 1500; ++i) step();  // another end and start
  });
  EXPECT_EQ(n, 0u);
  EXPECT_EQ(loop.step(), 3000);
  EXPECT_EQ(loop.episode(), 3);
}

}  // namespace
}  // namespace ntk_sac::sac
