// `ntk_sac train`: SAC in-process on a task (ntk_sac::sac::Trainer), resumable, SIGINT-safe.
#include <signal.h>

#include <atomic>
#include <cstdio>
#include <functional>
#include <iostream>
#include <memory>
#include <sstream>
#include <tuple>
#include <vector>

#include "commands.h"
#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/sac/trainer.h"

namespace ntk_sac::cli {
namespace {

std::atomic<bool> g_stop{false};

extern "C" void on_sigint(int) {
  g_stop = true;
  signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends the process at once
}

// Options with their values; a setting is applied only if given, so that a resumed run keeps
// the settings saved in its directory.
struct TrainOptions {
  std::string task, out, critic_init, hidden, activation, actor_betas, critic_betas, alpha_betas;
  std::int64_t steps = 0, eval_every = 0, checkpoint_every = 0, log_every = 0, seed_steps = 0,
               capacity = 0;
  std::uint64_t seed = 0;
  int batch = 0, eval_episodes = 0, threads = 0, action_repeat = 0, actor_update_every = 0,
      target_update_every = 0;
  double lr = 0, actor_lr = 0, critic_lr = 0, alpha_lr = 0, tau = 0, discount = 0,
         init_temperature = 0, target_entropy = 0, progress_seconds = 0;
  bool fixed_temperature = false, parallel_critics = false, serial_critics = false;
  std::vector<std::pair<CLI::Option*, std::function<void(sac::TrainConfig&)>>> appliers;
};

std::pair<double, double> parse_betas(const std::string& text) {
  double b1 = 0, b2 = 0;
  char comma = 0;
  std::istringstream s(text);
  if (!(s >> b1 >> comma >> b2) || comma != ',')
    throw UsageError("train: betas '" + text + "' must be two numbers like 0.9,0.999");
  return {b1, b2};
}

void add_options(CLI::App* cmd, TrainOptions& o) {
  auto add = [&](CLI::Option* opt, std::function<void(sac::TrainConfig&)> apply) {
    o.appliers.emplace_back(opt, std::move(apply));
  };
  using C = sac::TrainConfig;
  add(cmd->add_option("--task", o.task, "task name (ntk_sac tasks)"),
      [&](C& c) { c.task = o.task; });
  add(cmd->add_option("--steps", o.steps, "environment steps in total (1000000)"),
      [&](C& c) { c.steps = o.steps; });
  add(cmd->add_option("--seed", o.seed, "random seed (1)"), [&](C& c) { c.seed = o.seed; });
  cmd->add_option("--out", o.out, "run directory (created; resumed if it holds a checkpoint)")
      ->required();
  add(cmd->add_option("--critic-init", o.critic_init,
                      "pretrained double critic (safetensors): both critics and the target"),
      [&](C& c) { c.critic_init = o.critic_init; });
  add(cmd->add_option("--hidden", o.hidden, "hidden widths of actor and critic (1024,1024)"),
      [&](C& c) { c.sac.hidden = nn::parse_widths(o.hidden); });
  add(cmd->add_option("--activation", o.activation, "relu or tanh (relu)"),
      [&](C& c) { c.sac.activation = nn::parse_activation(o.activation); });
  add(cmd->add_option("--batch", o.batch, "batch size (1024)"),
      [&](C& c) { c.sac.batch_size = o.batch; });
  add(cmd->add_option("--eval-every", o.eval_every, "steps between evaluations (10000)"),
      [&](C& c) { c.eval_every = o.eval_every; });
  add(cmd->add_option("--eval-episodes", o.eval_episodes, "episodes per evaluation (10)"),
      [&](C& c) { c.eval_episodes = o.eval_episodes; });
  add(cmd->add_option("--threads", o.threads, "GEMM threads; 0: 2 for widths >= 256, else 1 (0)"),
      [&](C& c) { c.threads = o.threads; });
  add(cmd->add_option("--action-repeat", o.action_repeat, "control steps per action (1)"),
      [&](C& c) { c.action_repeat = o.action_repeat; });
  add(cmd->add_option("--lr", o.lr, "actor, critic and alpha learning rate (1e-4)"),
      [&](C& c) { c.sac.actor_lr = c.sac.critic_lr = c.sac.alpha_lr = o.lr; });
  add(cmd->add_option("--actor-lr", o.actor_lr, "actor learning rate (1e-4)"),
      [&](C& c) { c.sac.actor_lr = o.actor_lr; });
  add(cmd->add_option("--critic-lr", o.critic_lr, "critic learning rate (1e-4)"),
      [&](C& c) { c.sac.critic_lr = o.critic_lr; });
  add(cmd->add_option("--alpha-lr", o.alpha_lr, "temperature learning rate (1e-4)"),
      [&](C& c) { c.sac.alpha_lr = o.alpha_lr; });
  add(cmd->add_option("--actor-betas", o.actor_betas, "Adam betas (0.9,0.999)"),
      [&](C& c) { std::tie(c.sac.actor_beta1, c.sac.actor_beta2) = parse_betas(o.actor_betas); });
  add(cmd->add_option("--critic-betas", o.critic_betas, "Adam betas (0.9,0.999)"), [&](C& c) {
    std::tie(c.sac.critic_beta1, c.sac.critic_beta2) = parse_betas(o.critic_betas);
  });
  add(cmd->add_option("--alpha-betas", o.alpha_betas, "Adam betas (0.9,0.999)"),
      [&](C& c) { std::tie(c.sac.alpha_beta1, c.sac.alpha_beta2) = parse_betas(o.alpha_betas); });
  add(cmd->add_option("--tau", o.tau, "soft target update coefficient (0.005)"),
      [&](C& c) { c.sac.critic_tau = o.tau; });
  add(cmd->add_option("--discount", o.discount, "discount (0.99)"),
      [&](C& c) { c.sac.discount = o.discount; });
  add(cmd->add_option("--init-temperature", o.init_temperature, "initial alpha (0.1)"),
      [&](C& c) { c.sac.init_temperature = o.init_temperature; });
  add(cmd->add_option("--target-entropy", o.target_entropy, "target entropy (-|A|)"),
      [&](C& c) { c.sac.target_entropy = o.target_entropy; });
  add(cmd->add_flag("--fixed-temperature", o.fixed_temperature, "do not learn alpha"),
      [&](C& c) { c.sac.learnable_temperature = !o.fixed_temperature; });
  add(cmd->add_option("--actor-update-every", o.actor_update_every, "actor update frequency (1)"),
      [&](C& c) { c.sac.actor_update_frequency = o.actor_update_every; });
  add(cmd->add_option("--target-update-every", o.target_update_every,
                      "critic target update frequency (2)"),
      [&](C& c) { c.sac.critic_target_update_frequency = o.target_update_every; });
  add(cmd->add_option("--seed-steps", o.seed_steps, "random-action steps before updates (5000)"),
      [&](C& c) { c.sac.num_seed_steps = o.seed_steps; });
  add(cmd->add_option("--capacity", o.capacity, "replay capacity in transitions (1000000)"),
      [&](C& c) { c.sac.replay_capacity = o.capacity; });
  add(cmd->add_flag("--parallel-critics", o.parallel_critics,
                    "with 2+ threads, run Q1 and Q2 on one thread each (default)"),
      [&](C& c) { c.sac.parallel_critics = true; });
  add(cmd->add_flag("--serial-critics", o.serial_critics, "run Q1 then Q2, each on all threads"),
      [&](C& c) { c.sac.parallel_critics = false; });
  add(cmd->add_option("--checkpoint-every", o.checkpoint_every,
                      "steps between checkpoints (10000)"),
      [&](C& c) { c.checkpoint_every = o.checkpoint_every; });
  add(cmd->add_option("--log-every", o.log_every, "steps between train.csv rows (1000)"),
      [&](C& c) { c.log_every = o.log_every; });
  add(cmd->add_option("--progress-seconds", o.progress_seconds,
                      "seconds between progress lines (10)"),
      [&](C& c) { c.progress_seconds = o.progress_seconds; });
}

int run_train(TrainOptions& o) {
  sac::TrainConfig config;
  if (auto saved = sac::Trainer::saved_config(o.out)) config = *saved;  // resume keeps settings
  for (auto& [opt, apply] : o.appliers) {
    if (opt->count() == 0) continue;
    try {
      apply(config);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("train: ") + e.what());
    }
  }
  config.out = o.out;
  std::unique_ptr<sac::Trainer> trainer;
  try {
    trainer = std::make_unique<sac::Trainer>(config, &std::cout);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("train: ") + e.what());
  } catch (const nn::CheckpointError& e) {
    throw UsageError(std::string("train: ") + e.what());
  }
  const auto& c = trainer->config();
  std::printf(
      "%s %s on %s: %lld steps, hidden %s %s, batch %d, seed %llu, %d thread(s), "
      "gemm %s, out %s\n",
      trainer->resumed() ? "resuming" : "training", "SAC", c.task.c_str(),
      static_cast<long long>(c.steps), nn::format_widths(c.sac.hidden).c_str(),
      nn::to_string(c.sac.activation).c_str(), c.sac.batch_size,
      static_cast<unsigned long long>(c.seed), c.resolved_threads(), nn::blas_backend().c_str(),
      c.out.c_str());
  if (trainer->resumed())
    std::printf("resumed at step %lld from %s\n", static_cast<long long>(trainer->step()),
                trainer->checkpoint_path().c_str());
  std::fflush(stdout);

  g_stop = false;
  struct sigaction action {};
  action.sa_handler = on_sigint;
  sigemptyset(&action.sa_mask);
  struct sigaction previous {};
  sigaction(SIGINT, &action, &previous);
  const auto outcome = trainer->run(&g_stop);
  sigaction(SIGINT, &previous, nullptr);
  if (outcome == sac::Trainer::Outcome::kInterrupted) {
    std::printf(
        "interrupted at step %lld: checkpoint saved to %s; run the same command to "
        "resume\n",
        static_cast<long long>(trainer->step()), trainer->checkpoint_path().c_str());
    return 130;
  }
  std::printf("done: %lld steps, last eval return %.1f; results in %s\n",
              static_cast<long long>(trainer->step()), trainer->last_eval_return(), c.out.c_str());
  return 0;
}

}  // namespace

void add_train_commands(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "train", "Train SAC in-process on a task (pytorch_sac defaults); resumes from --out");
  auto options = std::make_shared<TrainOptions>();
  add_options(cmd, *options);
  cmd->callback([options] {
    const int code = run_train(*options);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace ntk_sac::cli
