// ntk_sac: the ROS-free command-line front end of the core library (batch experiments).
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>

#include "commands.h"

namespace ntk_sac::cli {

std::atomic<bool> g_interrupted{false};

namespace {
extern "C" void on_sigint(int) {
  g_interrupted = true;
  signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends the process at once
}
}  // namespace

void watch_sigint() {
  struct sigaction action {};
  action.sa_handler = on_sigint;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
}

void require_writable_output(const std::string& command, const std::string& option,
                             const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  auto fail = [&](const std::string& why) {
    throw UsageError(command + ": " + option + " " + path + ": " + why);
  };
  if (p.filename().empty()) fail("names a directory, not a file");
  if (!fs::is_directory(dir, ec)) fail("directory " + dir.string() + " does not exist");
  if (::access(dir.c_str(), W_OK) != 0) fail("directory " + dir.string() + " is not writable");
  if (fs::is_directory(p, ec)) fail("is a directory");
  if (fs::exists(p, ec) && ::access(p.c_str(), W_OK) != 0) fail("is not writable");
}

}  // namespace ntk_sac::cli

int main(int argc, char** argv) {
  if (argc > 1)
    for (const char* command : {"train", "collect", "pretrain"})
      if (std::strcmp(argv[1], command) == 0) ntk_sac::cli::watch_sigint();
  CLI::App app{"ntk_sac: NTK-conditioning critic pretraining and SAC on MuJoCo control tasks"};
  app.require_subcommand(1);
  ntk_sac::cli::add_bench_commands(app);
  ntk_sac::cli::add_task_commands(app);
  ntk_sac::cli::add_train_commands(app);
  ntk_sac::cli::add_pretrain_commands(app);
  ntk_sac::cli::add_study_commands(app);
  ntk_sac::cli::add_pixel_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();  // a subcommand's own status, e.g. 130 after Ctrl-C
  } catch (const CLI::ParseError& e) {
    // --help is 0; every other command-line error is a usage error, whatever CLI11 numbers it.
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const ntk_sac::cli::UsageError& e) {
    std::fprintf(stderr, "ntk_sac: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ntk_sac: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
