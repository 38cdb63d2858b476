// Subcommands of the `ntk_sac` tool. Each subsystem adds its own in its own file.
#pragma once

#include <CLI/CLI.hpp>

namespace ntk_sac::cli {

void add_bench_commands(CLI::App& app);     // bench_commands.cpp
void add_task_commands(CLI::App& app);      // task_commands.cpp: tasks, rollout, render
void add_train_commands(CLI::App& app);     // train_commands.cpp: train (SAC)
void add_pretrain_commands(CLI::App& app);  // pretrain_commands.cpp: collect, pretrain, ntk

/// Thrown by a subcommand for a user error: printed as "ntk_sac <command>: <message>", exit 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace ntk_sac::cli
