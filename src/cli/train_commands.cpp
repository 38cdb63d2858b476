// `ntk_sac train`: the SAC training loop (sac/training_loop.h) on an in-process task, resumable
// and SIGINT-safe; `ntk_sac settings`: the table its options come from.
#include <atomic>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include "commands.h"
#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/sac/settings.h"
#include "ntk_sac/sac/training_loop.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::cli {
namespace {

// Every setting of the table is an option (--name-with-dashes, and its alias); values are kept
// as text and applied only if given, so that a resumed run keeps the settings of its directory.
struct TrainOptions {
  std::map<std::string, std::string> values;  // setting name -> text
  std::map<std::string, CLI::Option*> options;
  std::string lr;
  CLI::Option* lr_option = nullptr;
};

void add_options(CLI::App* cmd, TrainOptions& o) {
  for (const sac::Setting& s : sac::train_settings()) {
    std::string names = s.option();
    if (!s.alias.empty()) {
      std::string alias = s.alias;
      std::replace(alias.begin(), alias.end(), '_', '-');
      names += ",--" + alias;
    }
    const std::string value = s.default_text();
    CLI::Option* opt = cmd->add_option(names, o.values[s.name],
                                       s.help + " (" + (value.empty() ? "empty" : value) + ")");
    opt->type_name(s.kind == "flag"      ? "BOOL"
                   : s.kind == "integer" ? "INT"
                   : s.kind == "number"  ? "FLOAT"
                                         : "TEXT");
    if (s.kind == "flag") opt->expected(0, 1);  // `--pixels` alone means true
    o.options[s.name] = opt;
  }
  o.options["out"]->required();
  o.lr_option = cmd->add_option("--lr", o.lr, "actor_lr, critic_lr and alpha_lr at once");
}

sac::TrainConfig config_from(const TrainOptions& o) {
  const std::string out = o.values.at("out");
  sac::TrainConfig config;
  if (auto saved = sac::TrainingLoop::saved_config(out)) config = *saved;  // resume keeps them
  if (o.lr_option->count())
    for (const char* name : {"actor_lr", "critic_lr", "alpha_lr"})
      sac::find_setting(name).set(config, o.lr);
  for (const sac::Setting& s : sac::train_settings())
    if (o.options.at(s.name)->count()) {
      const std::string& value = o.values.at(s.name);
      s.set(config, s.kind == "flag" && value.empty() ? "true" : value);
    }
  return config;
}

int run_train(const TrainOptions& o) {
  std::unique_ptr<sac::TrainingLoop> loop;
  std::unique_ptr<tasks::Task> task;
  try {
    sac::TrainConfig config = config_from(o);
    config.validate();
    sac::resolve_action_repeat(config);
    tasks::TaskOptions options;
    options.action_repeat = config.action_repeat;
    task = tasks::make_task(config.task, options);  // unknown name: invalid_argument listing all
    loop = std::make_unique<sac::TrainingLoop>(
        config,
        sac::shape_of(*task, config.task, config.action_repeat,
                      config.pixels ? config.pixel.image_size : 0),
        &std::cout);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("train: ") + e.what());
  } catch (const nn::CheckpointError& e) {
    throw UsageError(std::string("train: ") + e.what());
  }
  const auto& c = loop->config();
  if (c.pixels)
    std::printf(
        "%s SAC+AE from %dx%d frames (stack %d, action repeat %d, decoder %s) on %s: %lld "
        "steps, hidden %s, batch %d, seed %llu, %d thread(s), out %s\n",
        loop->resumed() ? "resuming" : "training", c.pixel.image_size, c.pixel.image_size,
        c.pixel.frame_stack, c.action_repeat, c.pixel.decoder ? "pixel" : "none", c.task.c_str(),
        static_cast<long long>(c.steps), nn::format_widths(c.pixel.hidden).c_str(),
        c.pixel.batch_size, static_cast<unsigned long long>(c.seed), c.resolved_threads(),
        c.out.c_str());
  else
    std::printf(
        "%s SAC on %s: %lld steps, hidden %s %s, batch %d, seed %llu, %d thread(s), gemm %s, out "
        "%s\n",
        loop->resumed() ? "resuming" : "training", c.task.c_str(), static_cast<long long>(c.steps),
        nn::format_widths(c.sac.hidden).c_str(), nn::to_string(c.sac.activation).c_str(),
        c.sac.batch_size, static_cast<unsigned long long>(c.seed), c.resolved_threads(),
        nn::blas_backend().c_str(), c.out.c_str());
  if (loop->resumed())
    std::printf("resumed at step %lld from %s\n", static_cast<long long>(loop->step()),
                loop->checkpoint_path().c_str());
  std::fflush(stdout);

  const bool completed = run_in_process(*loop, *task, [] { return g_interrupted.load(); });
  if (!completed) {
    std::printf(
        "interrupted at step %lld: checkpoint saved to %s; run the same command to resume\n",
        static_cast<long long>(loop->step()), loop->checkpoint_path().c_str());
    return 130;
  }
  const auto eval = loop->last_eval();
  std::printf("done: %lld steps, last eval return %.1f; results in %s\n",
              static_cast<long long>(loop->step()), eval ? eval->mean() : 0.0, c.out.c_str());
  return 0;
}

}  // namespace

void add_train_commands(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "train", "Train SAC in-process on a task (pytorch_sac defaults); resumes from --out");
  auto options = std::make_shared<TrainOptions>();
  add_options(cmd, *options);
  cmd->callback([options] {
    // SIGINT is watched from the start of main() (commands.h): a Ctrl-C while the task loads
    // still ends in a clean stop.
    const int code = run_train(*options);
    if (code != 0) throw CLI::RuntimeError(code);
  });

  auto* settings = app.add_subcommand(
      "settings", "The training settings: name, CLI option, default and help of each");
  auto format = std::make_shared<std::string>("yaml");
  settings
      ->add_option("--format", *format,
                   "yaml: config.yaml of the defaults; ros: agent_node's settings (task and "
                   "action_repeat are the simulator's), as in config/agent.yaml; markdown: the "
                   "table of docs/settings.md")
      ->check(CLI::IsMember({"yaml", "ros", "markdown"}));
  settings->callback([format] {
    if (*format == "markdown") {
      std::cout << sac::settings_markdown();
      return;
    }
    std::istringstream yaml(sac::to_yaml(sac::TrainConfig{}));
    for (std::string line; std::getline(yaml, line);) {
      const bool simulators = line.rfind("task:", 0) == 0 || line.rfind("action_repeat:", 0) == 0;
      if (*format == "yaml" || !simulators) std::cout << line << "\n";
    }
  });
}

}  // namespace ntk_sac::cli
