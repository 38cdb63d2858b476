// `ntk_sac study`: learning compared over seeds (study/study.h, docs/studies.md).
//   plan FILE --dir D      one shell command per run (for GNU parallel, xargs -P, a Slurm array)
//   run-one FILE --dir D --run ID   one run: collect, pretrain (if its condition asks), train
//   run FILE --dir D --jobs N       every run, N at a time on this machine, resumable, with ETA
//   report D [--partial]            curves and tables with bootstrap confidence intervals, plots
// A run's steps are this tool's own commands (collect, pretrain, train) started as processes, so
// each leaves the files it always leaves, and an interrupted run resumes where it stopped.
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "commands.h"
#include "ntk_sac/sac/agent.h"
#include "ntk_sac/sac/critic.h"
#include "ntk_sac/sac/pixel_agent.h"
#include "ntk_sac/sac/settings.h"
#include "ntk_sac/study/statistics.h"
#include "ntk_sac/study/study.h"
#include "ntk_sac/support/atomic_file.h"
#include "ntk_sac/support/duration.h"
#include "ntk_sac/support/files.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::cli {
namespace fs = std::filesystem;
namespace {

std::atomic<bool> g_interrupted{false};
// The running children, forwarded a SIGINT: fixed slots of atomics, safe to read in a handler.
constexpr std::size_t kMaxChildren = 256;
std::array<std::atomic<pid_t>, kMaxChildren> g_children{};

extern "C" void on_study_sigint(int) {
  g_interrupted = true;
  for (const auto& slot : g_children)
    if (const pid_t pid = slot.load(); pid > 0) kill(pid, SIGINT);
}

void set_children(const std::vector<pid_t>& pids) {
  for (std::size_t i = 0; i < kMaxChildren; ++i) g_children[i].store(i < pids.size() ? pids[i] : 0);
}

void install_sigint() {
  struct sigaction action {};
  action.sa_handler = on_study_sigint;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
}

std::string self() { return fs::read_symlink("/proc/self/exe").string(); }

std::string absolute(const std::string& path) { return fs::absolute(path).lexically_normal(); }

// Starts `args` with stdout (if `out` is given) and stderr appended to `log`. The child gets a
// process group of its own, so that a Ctrl-C (SIGINT to the terminal's foreground group) reaches
// it once, forwarded by this process: a second SIGINT would end a `train` before its checkpoint.
// It dies with this process (PR_SET_PDEATHSIG), as it would in one group with it.
pid_t start(const std::vector<std::string>& args, const fs::path& log, const fs::path& out = {}) {
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid == 0) {
    setpgid(0, 0);
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);  // the parent died before prctl
    signal(SIGINT, SIG_DFL);
    FILE* l = std::fopen(log.c_str(), "a");
    if (l) {
      dup2(fileno(l), STDERR_FILENO);
      dup2(fileno(l), STDOUT_FILENO);
    }
    if (!out.empty()) {
      FILE* o = std::fopen(out.c_str(), "w");
      if (o) dup2(fileno(o), STDOUT_FILENO);
    }
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  if (pid < 0) throw std::runtime_error("cannot start " + args[0]);
  return pid;
}

int exit_code(int status) {
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Runs one step of a run to its end; its exit code (130: interrupted).
int step(const std::vector<std::string>& args, const fs::path& log, const fs::path& out = {}) {
  {
    std::ofstream l(log, std::ios::app);
    l << "$";
    for (const auto& a : args) l << " " << a;
    l << "\n";
  }
  const pid_t pid = start(args, log, out);
  set_children({pid});
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  set_children({});
  return exit_code(status);
}

const study::Run& find_run(const std::vector<study::Run>& runs, const std::string& id) {
  for (const auto& r : runs)
    if (r.id == id) return r;
  throw UsageError("study: no run '" + id + "' in the study (`ntk_sac study plan` lists them)");
}

// The train command's options: every setting that differs from its default.
std::vector<std::string> train_args(const study::Run& run, int threads) {
  std::vector<std::string> args{self(), "train"};
  const sac::TrainConfig defaults;
  for (const sac::Setting& s : sac::train_settings()) {
    const std::string value = s.get(run.config);
    if (s.name == "threads" || (value == s.get(defaults) && s.name != "task" && s.name != "seed"))
      continue;
    args.push_back(s.option());
    args.push_back(value);
  }
  args.push_back("--threads");
  args.push_back(std::to_string(threads));
  args.push_back("--progress-seconds");
  args.push_back("60");
  return args;
}

// collect, the initial critic, Algorithm 1: each skipped when its output is already there. A
// pixel run (pixels: true) collects the camera's frames with the transitions, at the action repeat
// it trains with, and pretrains its SAC+AE critic, encoder included.
int pretrain_steps(const study::Run& run, const fs::path& dir, const fs::path& log, int threads) {
  const study::Pretraining& p = run.pretraining;
  const fs::path bag = dir / "experience.bag", start = dir / "critic_start.safetensors",
                 json = dir / "pretrain.json";
  const std::string seed = std::to_string(run.seed);
  sac::TrainConfig resolved = run.config;
  sac::resolve_action_repeat(resolved);  // 0: the run's own choice (1 for state runs)
  if (!fs::exists(bag)) {
    // Under another name until complete: an interrupted collect closes a shorter bag.
    const fs::path partial = dir / "experience.partial.bag";
    std::vector<std::string> collect{self(),   "collect",    "--task",
                                     run.task, "--episodes", std::to_string(p.episodes),
                                     "--seed", seed};
    collect.insert(collect.end(), {"--action-repeat", std::to_string(resolved.action_repeat),
                                   "--out", partial.string()});
    if (run.config.pixels)
      collect.insert(collect.end(),
                     {"--pixels", "--image-size", std::to_string(run.config.pixel.image_size)});
    const int code = step(collect, log);
    if (code != 0) {
      fs::remove(partial);
      return code;
    }
    fs::rename(partial, bag);
  }
  if (fs::exists(json)) return 0;
  // Pretraining starts from the critic this run's SAC agent would start from: the same agent
  // built here, so every condition of a seed and architecture shares it.
  if (!fs::exists(start)) {
    if (run.config.pixels) {
      const auto task = tasks::make_task(run.task, {});
      const sac::PixelSacAgent agent(task->action_dim(), resolved.pixel_agent(), run.seed);
      nn::SafeTensors st;
      agent.save_critic(st);
      st.metadata["task"] = run.task;
      nn::save_safetensors(start.string(), st);
    } else {
      tasks::TaskOptions options;
      options.action_repeat = resolved.action_repeat;
      const auto task = tasks::make_task(run.task, options);
      const sac::SacAgent agent(task->obs_dim(), task->action_dim(), run.config.sac, run.seed,
                                task->episode_length());
      sac::save_critic(start.string(), agent.critic(), {{"task", run.task}});
    }
  }
  std::vector<std::string> args{self(),      "pretrain",
                                "--bag",     bag.string(),
                                "--task",    run.task,
                                "--init",    start.string(),
                                "--seed",    seed,
                                "--out",     (dir / "critic_pretrained.safetensors").string(),
                                "--threads", std::to_string(threads),
                                "--json"};
  auto add = [&](const char* option, double v) {
    if (v == 0) return;  // the preset's
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    args.push_back(option);
    args.push_back(buf);
  };
  add("--epochs", p.epochs);
  add("--lr", p.lr);
  add("--a", p.a);
  add("--b", p.b);
  add("--mu", p.mu);
  add("--batch", p.batch);
  add("--num-u", p.num_u);
  const fs::path partial = json.string() + ".partial";
  const int code = step(args, log, partial);
  if (code != 0) return code;
  fs::rename(partial, json);
  return 0;
}

int run_one(const study::StudyFile& s, const std::string& dir, const std::string& id, int threads) {
  const auto runs = study::expand(s, dir);
  const study::Run& run = find_run(runs, id);
  const fs::path rdir = fs::path(dir) / run.id;
  fs::create_directories(rdir);
  if (fs::exists(rdir / "done")) return 0;
  support::write_file_atomically((rdir / "run.yaml").string(),
                                 "id: " + run.id + "\ntask: " + run.task + "\ncondition: " +
                                     run.condition + "\nseed: " + std::to_string(run.seed) +
                                     "\npretraining: \"" + run.pretraining.describe() + "\"\n");
  const fs::path log = rdir / "log.txt";
  sac::TrainConfig config = run.config;
  if (run.pretraining.enabled) {
    const int code = pretrain_steps(run, rdir, log, threads);
    if (code != 0) return code;
    config.critic_init = (rdir / "critic_pretrained.safetensors").string();
  }
  study::Run training = run;
  training.config = config;
  const int code = step(train_args(training, threads), log);
  if (code != 0) return code;
  std::ofstream(rdir / "done") << "done\n";
  return 0;
}

int threads_per_run(int jobs, int threads) {
  if (threads > 0) return threads;
  const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
  return std::max(1, cores / std::max(1, jobs));
}

// Training steps a run has done: the last train.csv row (or all, when it is done).
std::int64_t steps_done(const study::Run& run, const std::string& dir) {
  const fs::path rdir = fs::path(dir) / run.id;
  if (fs::exists(rdir / "done")) return run.config.steps;
  const fs::path csv = rdir / "train" / "train.csv";
  if (!fs::exists(csv)) return 0;  // not started
  const std::string last = support::last_nonempty_line(support::read_regular_file(csv.string()));
  if (last.empty() || !std::isdigit(static_cast<unsigned char>(last[0]))) return 0;  // header
  std::int64_t step = 0;
  const auto [end, error] = std::from_chars(last.data(), last.data() + last.size(), step);
  if (error != std::errc() || (end != last.data() + last.size() && *end != ','))
    throw std::runtime_error(csv.string() + ": the last row ('" + last.substr(0, 80) +
                             "') does not start with a step count");
  return std::min<std::int64_t>(step, run.config.steps);
}

std::vector<pid_t> pids_of(const std::map<pid_t, std::size_t>& running) {
  std::vector<pid_t> pids;
  for (const auto& [pid, run] : running) pids.push_back(pid);
  return pids;
}

int run_all(const study::StudyFile& s, const std::string& file, const std::string& dir, int jobs,
            int threads, double progress_seconds) {
  const auto runs = study::expand(s, dir);
  if (jobs > int(kMaxChildren)) throw UsageError("study run: --jobs is at most 256");
  const int per_run = threads_per_run(jobs, threads);
  std::int64_t total = 0, at_start = 0;
  for (const auto& r : runs) {
    total += r.config.steps;
    at_start += steps_done(r, dir);
  }
  std::printf(
      "study %s: %zu runs (%zu tasks x %zu conditions x %zu seeds), %d at a time, %d "
      "thread(s) each, in %s\n",
      s.name.c_str(), runs.size(), s.tasks.size(), s.conditions.size(), s.seeds.size(), jobs,
      per_run, dir.c_str());
  std::fflush(stdout);
  std::map<pid_t, std::size_t> running;
  std::size_t next = 0, done = 0, failed = 0;
  const auto started = std::chrono::steady_clock::now();
  auto last_report = started;
  auto report = [&](bool force) {
    const auto now = std::chrono::steady_clock::now();
    if (!force && std::chrono::duration<double>(now - last_report).count() < progress_seconds)
      return;
    last_report = now;
    std::int64_t steps = 0;
    for (const auto& r : runs) steps += steps_done(r, dir);
    const double elapsed = std::chrono::duration<double>(now - started).count();
    // A resumed run first drops its steps past its checkpoint: count from the lowest total seen.
    at_start = std::min(at_start, steps);
    const double rate = elapsed > 0 ? double(steps - at_start) / elapsed : 0;
    std::printf(
        "runs %zu/%zu done, %zu running, %zu failed; steps %lld/%lld (%.1f%%), %.3g steps/s, "
        "ETA %s\n",
        done, runs.size(), running.size(), failed, static_cast<long long>(steps),
        static_cast<long long>(total), 100.0 * double(steps) / double(total), rate,
        support::format_duration(rate > 0 ? double(total - steps) / rate : -1).c_str());
    std::fflush(stdout);
  };
  while ((next < runs.size() && !g_interrupted) || !running.empty()) {
    while (!g_interrupted && next < runs.size() && int(running.size()) < jobs) {
      const study::Run& r = runs[next];
      const fs::path rdir = fs::path(dir) / r.id;
      fs::create_directories(rdir);
      if (fs::exists(rdir / "done")) {
        ++done;
        ++next;
        continue;
      }
      const pid_t pid = start({self(), "study", "run-one", file, "--dir", dir, "--run", r.id,
                               "--threads", std::to_string(per_run)},
                              rdir / "study.log");
      running[pid] = next++;
      set_children(pids_of(running));
    }
    int status = 0;
    const pid_t pid = waitpid(-1, &status, WNOHANG);
    if (pid > 0 && running.count(pid)) {
      const study::Run& r = runs[running[pid]];
      const int code = exit_code(status);
      if (code == 0) {
        ++done;
      } else if (code != 130) {
        ++failed;
        std::printf("run %s failed (exit %d): see %s\n", r.id.c_str(), code,
                    (fs::path(dir) / r.id / "log.txt").c_str());
      }
      running.erase(pid);
      set_children(pids_of(running));
      report(true);
      continue;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    report(false);
  }
  report(true);
  if (g_interrupted) {
    std::printf(
        "interrupted: every started run saved a checkpoint; run the same command to "
        "resume\n");
    return 130;
  }
  std::printf("study done: %zu runs, %zu failed; `ntk_sac study report %s` for the results\n", done,
              failed, dir.c_str());
  return failed ? 1 : 0;
}

// ---- The report ----------------------------------------------------------------------------

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}
std::string fmt(const study::Interval& i) {
  return fmt(i.estimate) + " [" + fmt(i.low) + ", " + fmt(i.high) + "]";
}

std::string ratio(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

using SeedCurves = std::map<std::uint64_t, study::Curve>;

study::Curve prefix(const study::Curve& c, std::size_t n) {
  return {{c.steps.begin(), c.steps.begin() + long(n)},
          {c.returns.begin(), c.returns.begin() + long(n)}};
}

// Condition minus reference, per seed both have, over the evaluations every such seed reached of
// both; then the bootstrap over seeds.
struct PairedDifference {
  std::size_t seeds = 0;
  std::int64_t step = 0;  // of the final evaluation compared
  study::Interval final, auc;
};
PairedDifference paired_difference(const SeedCurves& condition, const SeedCurves& reference) {
  std::size_t common = SIZE_MAX;
  std::vector<std::uint64_t> seeds;
  for (const auto& [seed, c] : condition)
    if (reference.count(seed)) {
      seeds.push_back(seed);
      common = std::min({common, c.steps.size(), reference.at(seed).steps.size()});
    }
  PairedDifference d;
  if (seeds.empty() || common == 0) return d;
  std::vector<double> finals, aucs;
  for (const auto seed : seeds) {
    const auto c = prefix(condition.at(seed), common), r = prefix(reference.at(seed), common);
    finals.push_back(c.returns.back() - r.returns.back());
    aucs.push_back(study::area_under_curve(c) - study::area_under_curve(r));
  }
  d.seeds = seeds.size();
  d.step = condition.at(seeds.front()).steps[common - 1];
  d.final = study::bootstrap_mean(finals);
  d.auc = study::bootstrap_mean(aucs);
  return d;
}

// The NTK ratio (mean |off-diagonal| / mean diagonal) of head 1 before and after pretraining.
std::optional<std::pair<double, double>> ntk_ratios(const fs::path& json) {
  if (!fs::exists(json)) return std::nullopt;
  const nlohmann::json j =
      nlohmann::json::parse(support::read_regular_file(json.string()), nullptr, false);
  if (j.is_discarded() || !j.contains("before") || !j.contains("after") || j["before"].empty() ||
      j["after"].empty())
    return std::nullopt;
  return std::make_pair(j["before"][0].value("ratio", NAN), j["after"][0].value("ratio", NAN));
}

// A run's wall time so far: the wall_s of the last row of its episodes.csv (training, evaluation
// and checkpoints, summed over the sessions of a resumed run; not collection or pretraining).
std::optional<double> wall_seconds(const fs::path& episodes) {
  if (!fs::exists(episodes)) return std::nullopt;
  const std::string text = support::read_regular_file(episodes.string());
  const std::string header = text.substr(0, text.find('\n'));
  if (header.size() < 7 || header.compare(header.size() - 7, 7, ",wall_s")) return std::nullopt;
  const std::string last = support::last_nonempty_line(text);
  const auto comma = last.rfind(',');
  if (comma == std::string::npos) return std::nullopt;
  char* end = nullptr;
  const double w = std::strtod(last.c_str() + comma + 1, &end);
  if (end == last.c_str() + comma + 1 || !std::isfinite(w)) return std::nullopt;
  return w;
}

// A run's ntk.csv (sac/ntk_monitor.h): per row the step and the two metrics the report draws.
struct NtkCurve {
  std::vector<std::int64_t> steps;
  std::vector<double> ratio, interference;
};
NtkCurve read_ntk_csv(const fs::path& path) {
  NtkCurve c;
  std::istringstream in(support::read_regular_file(path.string()));
  std::string line;
  std::getline(in, line);  // header: step,updates,...,ratio(4),...,td_interference_ratio(8)
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    const auto bad_row = [&] {
      return std::runtime_error("report: " + path.string() + " line " + std::to_string(n) +
                                ": bad row '" + line.substr(0, 80) + "'");
    };
    std::vector<std::string> f;
    std::istringstream fields(line);
    for (std::string x; std::getline(fields, x, ',');) f.push_back(x);
    if (f.size() != 9) throw bad_row();
    try {
      c.steps.push_back(std::stoll(f[0]));
      c.ratio.push_back(std::stod(f[4]));
      c.interference.push_back(std::stod(f[8]));
    } catch (const std::logic_error&) {  // stoll/stod: not a number, or out of range
      throw bad_row();
    }
  }
  return c;
}

int report(const std::string& dir, bool partial) {
  const study::StudyFile s = study::load_study((fs::path(dir) / "study.yaml").string());
  const auto runs = study::expand(s, dir);
  const fs::path out = fs::path(dir) / "report";
  fs::create_directories(out);
  std::ostringstream curves, ntk_curves, summary, pairs, md;  // written atomically once complete
  pairs << "task,condition,reference,seeds,final_step,final_diff,final_diff_low,final_diff_high,"
           "auc_diff,auc_diff_low,auc_diff_high\n";
  curves << "task,condition,step,mean,low,high,seeds\n";
  ntk_curves << "task,condition,step,metric,mean,low,high,seeds\n";
  summary << "task,condition,seeds,final_step,final,final_low,final_high,auc,auc_low,auc_high,"
             "threshold,reached,steps_to_threshold,stt_low,stt_high,final_diff,final_diff_low,"
             "final_diff_high,auc_diff,auc_diff_low,auc_diff_high,ntk_ratio_before,"
             "ntk_ratio_after,wall_hours\n";
  md << "# Study " << s.name << "\n\nMean over seeds with 95% percentile bootstrap intervals "
     << "(10000 resamples). Final: the last evaluation all seeds reached; AUC: the mean return "
     << "over training (area under the evaluation curve / steps); steps to threshold: over the "
     << "seeds that reached it; differences: paired by seed, condition minus " << s.baseline
     << ". Steps are environment steps (a pixel run's agent steps times its action repeat).\n";
  if (partial)
    md << "\n**Partial**: runs under way are included to their last evaluation, so a condition's "
          "final is its seeds' last common evaluation, not the study's end.\n";
  std::size_t missing = 0, under_way = 0;
  for (const std::string& task : s.tasks) {
    std::map<std::string, std::map<std::uint64_t, study::Curve>> by_condition;
    std::map<std::string, std::map<std::uint64_t, NtkCurve>> ntk_by_condition;
    for (const auto& r : runs) {
      if (r.task != task) continue;
      // Finished runs only, unless `partial`: a run under way would compare a shorter curve
      // with whole ones (partial cuts every condition to its seeds' common prefix).
      const fs::path eval = fs::path(r.config.out) / "eval.csv";
      const bool done = fs::exists(fs::path(dir) / r.id / "done");
      if (!fs::exists(eval) || !(done || partial)) {
        ++missing;
        continue;
      }
      study::Curve c = study::read_eval_csv(eval.string());
      if (c.steps.empty()) {  // started, not yet evaluated: none of its files is drawn
        ++missing;
        continue;
      }
      if (!done) ++under_way;
      // Environment steps on every axis: a pixel run's step is a frame of action_repeat controls.
      sac::TrainConfig resolved = r.config;
      sac::resolve_action_repeat(resolved);
      for (auto& step : c.steps) step *= resolved.action_repeat;
      by_condition[r.condition][r.seed] = std::move(c);
      const fs::path ntk = fs::path(r.config.out) / "ntk.csv";
      if (fs::exists(ntk)) {
        NtkCurve n = read_ntk_csv(ntk);
        for (auto& step : n.steps) step *= resolved.action_repeat;
        ntk_by_condition[r.condition][r.seed] = std::move(n);
      }
    }
    // Threshold: the study's, else half the best final mean over conditions.
    std::map<std::string, double> final_mean;
    for (auto& [cond, seeds] : by_condition) {
      double m = 0;
      for (auto& [seed, c] : seeds) m += c.returns.back() / double(seeds.size());
      final_mean[cond] = m;
    }
    double threshold = 0;
    if (s.thresholds.count(task)) {
      threshold = s.thresholds.at(task);
    } else {
      for (auto& [cond, m] : final_mean) threshold = std::max(threshold, 0.5 * m);
    }
    md << "\n## " << task << " (threshold " << fmt(threshold) << ")\n\n"
       << "| condition | seeds | final | AUC | steps to threshold (reached) | final - "
       << s.baseline << " | AUC - " << s.baseline
       << " | NTK |off|/diag before -> after pretraining | during training: first -> last | "
          "wall time (range over seeds) |\n"
       << "|---|---|---|---|---|---|---|---|---|---|\n";
    const auto& base = by_condition[s.baseline];
    for (const auto& c : s.conditions) {
      const auto& seeds = by_condition[c.name];
      if (seeds.empty()) continue;
      // Steps every seed has: the common prefix of their evaluation steps.
      std::size_t common = SIZE_MAX;
      for (auto& [seed, curve] : seeds) common = std::min(common, curve.steps.size());
      const auto& first = seeds.begin()->second;
      for (std::size_t k = 0; k < common; ++k) {
        std::vector<double> v;
        for (auto& [seed, curve] : seeds) v.push_back(curve.returns[k]);
        const auto i = study::bootstrap_mean(v);
        curves << task << "," << c.name << "," << first.steps[k] << "," << i.estimate << ","
               << i.low << "," << i.high << "," << v.size() << "\n";
      }
      // The NTK during training, over the rows every seed has.
      const auto& ntk_seeds = ntk_by_condition[c.name];
      std::size_t ntk_common = ntk_seeds.empty() ? 0 : SIZE_MAX;
      for (auto& [seed, curve] : ntk_seeds) ntk_common = std::min(ntk_common, curve.steps.size());
      std::string ntk_change = "-";
      for (std::size_t k = 0; k < ntk_common; ++k) {
        std::vector<double> ratios, interferences;
        for (auto& [seed, curve] : ntk_seeds) {
          ratios.push_back(curve.ratio[k]);
          interferences.push_back(curve.interference[k]);
        }
        const auto step = ntk_seeds.begin()->second.steps[k];
        for (const auto& [metric, v] :
             {std::pair{"ratio", ratios}, {"td_interference_ratio", interferences}}) {
          const auto i = study::bootstrap_mean(v);
          ntk_curves << task << "," << c.name << "," << step << "," << metric << "," << i.estimate
                     << "," << i.low << "," << i.high << "," << v.size() << "\n";
          if (std::string(metric) == "ratio" && k == 0) ntk_change = ratio(i.estimate);
          if (std::string(metric) == "ratio" && k + 1 == ntk_common && k > 0)
            ntk_change += " -> " + ratio(i.estimate) + " @ " + std::to_string(step);
        }
      }
      std::vector<double> finals, aucs, stts, before, after, walls;
      for (auto& [seed, curve] : seeds) {
        const study::Curve p = prefix(curve, common);
        finals.push_back(p.returns.back());
        aucs.push_back(study::area_under_curve(p));
        if (auto t = study::steps_to_threshold(p, threshold)) stts.push_back(double(*t));
        for (const auto& r : runs)
          if (r.task == task && r.condition == c.name && r.seed == seed) {
            if (auto n = ntk_ratios(fs::path(dir) / r.id / "pretrain.json")) {
              before.push_back(n->first);
              after.push_back(n->second);
            }
            if (auto w = wall_seconds(fs::path(r.config.out) / "episodes.csv"))
              walls.push_back(*w / 3600);
          }
      }
      const auto fi = study::bootstrap_mean(finals), ai = study::bootstrap_mean(aucs);
      const study::Interval si = stts.empty() ? study::Interval{} : study::bootstrap_mean(stts);
      const PairedDifference to_base = paired_difference(seeds, base);
      const study::Interval fd = to_base.final, ad = to_base.auc;
      double rb = NAN, ra = NAN;
      if (!before.empty()) {
        rb = ra = 0;
        for (std::size_t k = 0; k < before.size(); ++k) {
          rb += before[k] / double(before.size());
          ra += after[k] / double(after.size());
        }
      }
      // Wall time: mean over the seeds whose episodes.csv has it, with the range.
      double wall = NAN;
      std::string wall_text;
      if (!walls.empty()) {
        wall = 0;
        for (double w : walls) wall += w / double(walls.size());
        const auto [lo, hi] = std::minmax_element(walls.begin(), walls.end());
        wall_text = support::format_duration(wall * 3600);
        if (walls.size() > 1)
          wall_text += " (" + support::format_duration(*lo * 3600) + " to " +
                       support::format_duration(*hi * 3600) + ")";
      }
      summary << task << "," << c.name << "," << seeds.size() << "," << first.steps[common - 1]
              << "," << fi.estimate << "," << fi.low << "," << fi.high << "," << ai.estimate << ","
              << ai.low << "," << ai.high << "," << threshold << "," << stts.size() << ","
              << si.estimate << "," << si.low << "," << si.high << "," << fd.estimate << ","
              << fd.low << "," << fd.high << "," << ad.estimate << "," << ad.low << "," << ad.high
              << "," << rb << "," << ra << "," << wall << "\n";
      md << "| " << c.name << " | " << seeds.size() << " | " << fmt(fi) << " @ "
         << first.steps[common - 1] << " | " << fmt(ai) << " | "
         << (stts.empty() ? std::string("-") : fmt(si)) << " (" << stts.size() << "/"
         << seeds.size() << ") | " << (c.name == s.baseline ? "-" : fmt(fd)) << " | "
         << (c.name == s.baseline ? "-" : fmt(ad)) << " | "
         << (before.empty() ? std::string("-") : ratio(rb) + " -> " + ratio(ra)) << " | "
         << ntk_change << " | " << (walls.empty() ? std::string("-") : wall_text) << " |\n";
    }
    if (!s.pairs.empty())
      md << "\nPaired differences, condition minus reference (per seed, then the bootstrap):\n\n"
         << "| condition - reference | seeds | final | AUC |\n|---|---|---|---|\n";
    for (const auto& [condition, reference] : s.pairs) {
      const PairedDifference d =
          paired_difference(by_condition[condition], by_condition[reference]);
      if (d.seeds == 0) continue;
      md << "| " << condition << " - " << reference << " | " << d.seeds << " | " << fmt(d.final)
         << " @ " << d.step << " | " << fmt(d.auc) << " |\n";
      pairs << task << "," << condition << "," << reference << "," << d.seeds << "," << d.step
            << "," << d.final.estimate << "," << d.final.low << "," << d.final.high << ","
            << d.auc.estimate << "," << d.auc.low << "," << d.auc.high << "\n";
    }
  }
  support::write_file_atomically((out / "curves.csv").string(), curves.str());
  support::write_file_atomically((out / "ntk_curves.csv").string(), ntk_curves.str());
  support::write_file_atomically((out / "summary.csv").string(), summary.str());
  support::write_file_atomically((out / "pairs.csv").string(), pairs.str());
  support::write_file_atomically((out / "summary.md").string(), md.str());
  std::string left_out;
  if (under_way) left_out += " (" + std::to_string(under_way) + " runs under way, included)";
  if (missing)
    left_out += " (" + std::to_string(missing) + " runs " +
                (partial ? "without an evaluation yet" : "not finished yet") + ", left out)";
  std::printf("report: %s/{curves.csv,ntk_curves.csv,summary.csv,pairs.csv,summary.md}%s\n",
              out.c_str(), left_out.c_str());
  std::fflush(stdout);
  // The plots come from matplotlib (scripts/plot_study.py, next to this program when built).
  const fs::path plot = fs::path(self()).parent_path() / "plot_study.py";
  if (!fs::exists(plot)) throw std::runtime_error("report: no " + plot.string());
  const std::string command = "/usr/bin/python3 '" + plot.string() + "' '" + out.string() + "'";
  const int code = std::system(command.c_str());
  if (code != 0) throw std::runtime_error("report: plotting failed: " + command);
  return 0;
}

struct StudyArgs {
  std::string file, dir, run;
  bool partial = false;
  int jobs = 1, threads = 0;
  double progress_seconds = 30;
};

study::StudyFile load(const StudyArgs& a) {
  try {
    return study::load_study(a.file);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("study: ") + e.what());
  }
}

}  // namespace

void add_study_commands(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "study", "Studies over seeds: plan, run (resumable), report (docs/studies.md)");
  cmd->require_subcommand(1);
  auto a = std::make_shared<StudyArgs>();

  auto* plan =
      cmd->add_subcommand("plan", "One shell command per run (for parallel, a Slurm array)");
  plan->add_option("file", a->file, "study file (YAML)")->required();
  plan->add_option("--dir", a->dir, "study directory")->required();
  plan->add_option("--threads", a->threads, "GEMM threads per run (default 1)");
  plan->callback([a] {
    const auto s = load(*a);
    const std::string file = absolute(a->file), dir = absolute(a->dir);
    try {
      study::claim_directory(s, dir);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("study plan: ") + e.what());
    }
    for (const auto& r : study::expand(s, dir))
      std::printf("%s study run-one %s --dir %s --run %s --threads %d\n", self().c_str(),
                  file.c_str(), dir.c_str(), r.id.c_str(), a->threads > 0 ? a->threads : 1);
  });

  auto* one = cmd->add_subcommand("run-one", "One run of a study: its steps, resumable");
  one->add_option("file", a->file, "study file (YAML)")->required();
  one->add_option("--dir", a->dir, "study directory")->required();
  one->add_option("--run", a->run, "run id (task/condition/seedS)")->required();
  one->add_option("--threads", a->threads, "GEMM threads (default 1)");
  one->callback([a] {
    const auto s = load(*a);
    const std::string dir = absolute(a->dir);
    try {
      study::claim_directory(s, dir);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("study run-one: ") + e.what());
    }
    install_sigint();
    const int code = run_one(s, dir, a->run, a->threads > 0 ? a->threads : 1);
    if (code != 0) throw CLI::RuntimeError(code);
  });

  auto* run = cmd->add_subcommand("run", "Every run of a study on this machine, resumable");
  run->add_option("file", a->file, "study file (YAML)")->required();
  run->add_option("--dir", a->dir, "study directory (created; a study there is resumed)")
      ->required();
  run->add_option("--jobs", a->jobs, "runs at a time (default 1)")->check(CLI::PositiveNumber);
  run->add_option("--threads", a->threads, "GEMM threads per run (default: cores / jobs)");
  run->add_option("--progress-seconds", a->progress_seconds, "seconds between progress lines");
  run->callback([a] {
    const auto s = load(*a);
    const std::string file = absolute(a->file), dir = absolute(a->dir);
    try {
      study::claim_directory(s, dir);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("study run: ") + e.what());
    }
    install_sigint();
    const int code = run_all(s, file, dir, a->jobs, a->threads, a->progress_seconds);
    if (code != 0) throw CLI::RuntimeError(code);
  });

  auto* rep = cmd->add_subcommand("report", "Curves, tables and plots of a study directory");
  rep->add_option("dir", a->dir, "study directory")->required();
  rep->add_flag("--partial", a->partial,
                "include runs under way, to their last evaluation (a look at a study in progress)");
  rep->callback([a] {
    if (!fs::exists(fs::path(a->dir) / "study.yaml"))
      throw UsageError("study report: '" + a->dir + "' holds no study (no study.yaml)");
    report(absolute(a->dir), a->partial);
  });
}

}  // namespace ntk_sac::cli
