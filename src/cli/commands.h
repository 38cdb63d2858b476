// Subcommands of the `ntk_sac` tool. Each subsystem adds its own in its own file.
#pragma once

#include <CLI/CLI.hpp>
#include <atomic>
#include <stdexcept>
#include <string>

namespace ntk_sac::cli {

void add_bench_commands(CLI::App& app);     // bench_commands.cpp
void add_task_commands(CLI::App& app);      // task_commands.cpp: tasks, rollout, render
void add_train_commands(CLI::App& app);     // train_commands.cpp: train (SAC)
void add_pretrain_commands(CLI::App& app);  // pretrain_commands.cpp: collect, pretrain, ntk
void add_study_commands(CLI::App& app);     // study_commands.cpp: study plan, run, run-one, report
void add_pixel_commands(CLI::App& app);     // pixel_commands.cpp: pixel-outputs

/// Exit statuses of `ntk_sac` (main.cpp): 0 done; 1 failed during the work (e.g. a write error,
/// a diverged pretraining); 2 a usage error, reported before any work (a bad option or value, an
/// unknown task, an unreadable input, an unwritable output); 130 interrupted by SIGINT (Ctrl-C),
/// after saving what there was to save.
constexpr int kExitInterrupted = 130;

/// Set by the first SIGINT (Ctrl-C) once watch_sigint() ran; a second one ends the process at
/// once. main() calls watch_sigint() first thing for the commands that stop cleanly on Ctrl-C
/// (train, collect, pretrain), so that a Ctrl-C while they start up is a clean stop too.
extern std::atomic<bool> g_interrupted;
void watch_sigint();

/// Thrown by a subcommand for a user error: printed as "ntk_sac <command>: <message>", exit 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Throws UsageError unless `path` can be written as a file: its directory exists and is
/// writable, and it is not a directory or a read-only file. For checking outputs before the work.
void require_writable_output(const std::string& command, const std::string& option,
                             const std::string& path);

}  // namespace ntk_sac::cli
