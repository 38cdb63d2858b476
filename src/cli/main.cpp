// ntk_sac: the ROS-free command-line front end of the core library (batch experiments).
#include <cstdio>
#include <exception>

#include "commands.h"

int main(int argc, char** argv) {
  CLI::App app{"ntk_sac: NTK-conditioning critic pretraining and SAC on MuJoCo control tasks"};
  app.require_subcommand(1);
  ntk_sac::cli::add_bench_commands(app);
  ntk_sac::cli::add_task_commands(app);
  ntk_sac::cli::add_train_commands(app);
  ntk_sac::cli::add_pretrain_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const ntk_sac::cli::UsageError& e) {
    std::fprintf(stderr, "ntk_sac: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ntk_sac: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
