// `ntk_sac collect`, `ntk_sac pretrain`, `ntk_sac ntk`: experience bags, Algorithm 1 and the
// value-NTK toolkit from the command line (the pretrain library does the work).
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.h"
#include "ntk_sac/bag/transition_bag.h"
#include "ntk_sac/nn/blas.h"
#include "ntk_sac/pretrain/pixel_critic.h"
#include "ntk_sac/pretrain/pretrainer.h"
#include "ntk_sac/sac/ntk_monitor.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::cli {
namespace {

pretrain::Experience load_bags(const std::vector<std::string>& bags, const std::string& topic,
                               std::int64_t cap, const std::string& task) {
  bag::ReadOptions ro;
  ro.topic = topic;
  ro.max_transitions = cap;
  ro.task = task;
  std::vector<std::string> warnings;
  pretrain::Experience e;
  try {
    e = bag::read_experience(bags, ro, &warnings);
  } catch (const bag::BagError& err) {
    throw UsageError(err.what());
  }
  for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  return e;
}

pretrain::PixelExperience load_pixel_bags(const std::vector<std::string>& bags,
                                          const std::string& topic, std::int64_t cap,
                                          const std::string& task, int frame_stack,
                                          int image_size) {
  bag::ReadOptions ro;
  ro.topic = topic;
  ro.max_transitions = cap;
  ro.task = task;
  std::vector<std::string> warnings;
  pretrain::PixelExperience e;
  try {
    e = bag::read_pixel_experience(bags, ro, frame_stack, image_size, bag::kDefaultFrameTopic,
                                   &warnings);
  } catch (const bag::BagError& err) {
    throw UsageError(err.what());
  }
  for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  return e;
}

// A pixel critic file's architecture, or a UsageError saying why `path` is not one (`what`
// names the bag that needs it).
pretrain::PixelCriticSpec pixel_critic_spec(const std::string& path, const std::string& what) {
  if (!pretrain::is_pixel_critic_file(path)) {
    std::string problem;
    try {
      pretrain::load_pixel_critic<float>(path);
    } catch (const nn::CheckpointError& e) {
      problem = e.what();
    }
    throw UsageError(problem + " (" + what + ")");
  }
  try {
    return pretrain::load_pixel_critic<float>(path)->spec();
  } catch (const nn::CheckpointError& e) {
    throw UsageError(e.what());
  }
}

void print_metrics_row(const std::string& label, const pretrain::NtkMetrics& m) {
  std::printf("%-28s %5d %12.5g %12.5g %8.4f %8.3f %6d\n", label.c_str(), m.n, m.mean_diagonal,
              m.mean_abs_off_diagonal, m.ratio, m.condition7_fraction, m.effective_rank);
}

void print_metrics_header() {
  std::printf("%-28s %5s %12s %12s %8s %8s %6s\n", "", "n", "mean diag", "mean |off|", "ratio",
              "cond(7)", "srank");
}

// ---- collect --------------------------------------------------------------------------------

void add_collect(CLI::App& app) {
  struct Args {
    pretrain::CollectOptions o;
    std::string out, topic = "/transition", frame_topic = bag::kDefaultFrameTopic;
    bool pixels = false, lz4 = false;
    int image_size = 84;
  };
  auto a = std::make_shared<Args>();
  auto* sub = app.add_subcommand(
      "collect", "Run a uniform random policy and write its transitions to a rosbag");
  sub->add_option("--task", a->o.task, "Task name (see `ntk_sac tasks`)")->required();
  sub->add_option("--episodes", a->o.episodes, "Episodes (the paper: 100)")->capture_default_str();
  sub->add_option("--seed", a->o.seed, "Seed of the policy and the episode resets")
      ->capture_default_str();
  auto* repeat = sub->add_option("--action-repeat", a->o.action_repeat,
                                 "Control steps per agent step (default 1; with --pixels the "
                                 "PlaNet protocol's: cartpole 8, reacher/cheetah/ball_in_cup 4, "
                                 "finger/walker 2, others 2)");
  sub->add_option("--out", a->out, "Output bag (written as OUT.active, renamed when complete)")
      ->required();
  sub->add_option("--topic", a->topic, "Topic of the ntk_sac/Transition messages")
      ->capture_default_str();
  sub->add_flag("--pixels", a->pixels,
                "Also record the task camera's RGB frames (ntk_sac/Frame, each once) for "
                "pretraining pixel critics");
  sub->add_option("--image-size", a->image_size, "Frame width and height with --pixels")
      ->capture_default_str();
  sub->add_option("--frame-topic", a->frame_topic, "Topic of the frames with --pixels")
      ->capture_default_str();
  sub->add_flag("--lz4", a->lz4, "Compress the bag's chunks with LZ4 (as rosbag record --lz4)");
  sub->callback([a, repeat] {
    tasks::TaskSpec spec;
    try {
      spec = tasks::task_spec(a->o.task);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
    if (a->pixels && !repeat->count())
      a->o.action_repeat = pretrain::pixel_action_repeat(a->o.task);
    if (a->o.episodes <= 0) throw UsageError("collect: --episodes must be positive");
    if (a->o.action_repeat <= 0) throw UsageError("collect: --action-repeat must be positive");
    if (a->image_size < 16 || a->image_size > 1024)
      throw UsageError("collect: --image-size must lie in [16, 1024]");
    require_writable_output("collect", "--out", a->out);
    std::unique_ptr<bag::TransitionBagWriter> writer;
    try {
      writer = std::make_unique<bag::TransitionBagWriter>(
          a->out, a->topic, spec.control_timestep * a->o.action_repeat, 768 * 1024, a->lz4);
    } catch (const bag::BagError& e) {
      throw UsageError(e.what());
    }
    std::uint32_t last_episode = 0;
    std::int64_t frames = 0;
    const auto start = std::chrono::steady_clock::now();
    // A Ctrl-C (g_interrupted, watched since main() began) stops after the episode; a write
    // error (BagError) ends the command with status 1 and a message.
    const auto sink = [&](const pretrain::Transition& t) {
      writer->write(t);
      if (t.episode != last_episode && (t.episode % 10 == 0)) {
        std::fprintf(stderr, "collect: episode %u/%d, %lld transitions\n", t.episode, a->o.episodes,
                     static_cast<long long>(writer->count()));
      }
      last_episode = t.episode;
    };
    std::int64_t n = 0;
    if (a->pixels) {
      try {
        n = pretrain::collect_random_pixels(
            a->o, a->image_size, sink,
            [&](const pretrain::Frame& f) {
              writer->write(f, a->frame_topic);
              ++frames;
            },
            &g_interrupted);
      } catch (const bag::BagError&) {
        throw;
      } catch (const std::runtime_error& e) {  // no EGL: nothing can be rendered
        throw std::runtime_error(std::string("collect --pixels: ") + e.what());
      }
    } else {
      n = pretrain::collect_random(a->o, sink, &g_interrupted);
    }
    writer->close();
    if (g_interrupted) {
      std::printf("collect: interrupted: %lld transitions of %s (whole episodes) -> %s\n",
                  static_cast<long long>(n), a->o.task.c_str(), a->out.c_str());
      throw CLI::RuntimeError(kExitInterrupted);
    }
    std::printf(
        "collect: %lld transitions of %s (%d episodes, seed %llu, action repeat %d) on %s "
        "-> %s\n",
        static_cast<long long>(n), a->o.task.c_str(), a->o.episodes,
        static_cast<unsigned long long>(a->o.seed), a->o.action_repeat, a->topic.c_str(),
        a->out.c_str());
    if (a->pixels) {
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::error_code ec;
      const auto bytes = std::filesystem::file_size(a->out, ec);
      std::printf(
          "collect: %lld frames %dx%d on %s, %.1f frames/s, %.0f bag bytes per "
          "transition\n",
          static_cast<long long>(frames), a->image_size, a->image_size, a->frame_topic.c_str(),
          double(frames) / seconds, ec || n == 0 ? 0.0 : double(bytes) / double(n));
    }
  });
}

// ---- pretrain -------------------------------------------------------------------------------

struct PretrainArgs {
  pretrain::PretrainConfig c;
  std::vector<std::string> bags;
  std::string topic, hidden = "1024,1024", activation = "relu", objective = "surrogate",
                     precision = "auto";
  std::int64_t cap = 0;
  int threads = 0, frame_stack = 3, image_size = 84;
  bool json = false, no_preset = false;
  // The hyperparameter options, to tell which were given (given ones win over the preset).
  CLI::Option *a = nullptr, *b = nullptr, *mu = nullptr, *lr = nullptr, *epochs = nullptr,
              *batch = nullptr, *num_u = nullptr;
};

void add_pretrain_options(CLI::App& sub, PretrainArgs& a) {
  sub.add_option("--bag", a.bags, "Experience bag(s) of ntk_sac/Transition")->required();
  sub.add_option("--topic", a.topic,
                 "Topic in the bags (default: every ntk_sac/Transition topic, e.g. the "
                 "`transition` of rosbag record)");
  sub.add_option("--max-transitions", a.cap, "Read at most this many transitions (0: all)");
  sub.add_option("--out", a.c.out_path, "Critic file (safetensors), saved after every epoch")
      ->required();
  sub.add_option("--task", a.c.task,
                 "Expected task; its config/tasks/<task>.yaml preset (Table A.1) gives the "
                 "defaults (without --task: the bag's task)");
  sub.add_flag("--no-preset", a.no_preset, "Ignore the task preset");
  a.a = sub.add_option("--a", a.c.a, "Coefficient of the gradient-norm term");
  a.b = sub.add_option("--b", a.c.b, "Coefficient of the cross term");
  a.mu = sub.add_option("--mu", a.c.mu, "Smoothing of the surrogate");
  a.lr = sub.add_option("--lr", a.c.lr, "lambda: SGD ascent learning rate");
  a.epochs = sub.add_option("--epochs", a.c.epochs, "Epochs over the experience");
  a.batch = sub.add_option("--batch", a.c.batch, "Pairs per step (the paper gives none)");
  a.num_u = sub.add_option("--num-u", a.c.num_u, "U draws averaged per step");
  sub.add_option("--seed", a.c.seed, "Seed of initialisation, minibatches and U draws")
      ->capture_default_str();
  sub.add_option("--hidden", a.hidden, "Critic hidden widths")->capture_default_str();
  sub.add_option("--activation", a.activation, "relu or tanh")->capture_default_str();
  sub.add_option("--init", a.c.init_path, "Start from this critic file (its architecture)");
  sub.add_option("--objective", a.objective, "surrogate (Eq. 12) or exact (Eq. 9)")
      ->capture_default_str();
  sub.add_option("--precision", a.precision, "auto (double when mu < 1e-4), float or double")
      ->capture_default_str();
  sub.add_option("--probe-n", a.c.probe_n, "State-action pairs of the NTK probe")
      ->capture_default_str();
  sub.add_option("--probe-seed,--probe-shuffle", a.c.probe_seed,
                 "Sample the probe with this seed across the whole experience; -1: the first "
                 "probe-n transitions (consecutive steps of one episode)")
      ->capture_default_str();
  sub.add_option("--threads", a.threads, "BLAS threads (0: the library's default)");
  sub.add_option("--frame-stack", a.frame_stack,
                 "Pixel bags: frames per observation of a fresh pixel critic (--init: its own)")
      ->capture_default_str();
  sub.add_option("--image-size", a.image_size,
                 "Pixel bags: frame width and height of a fresh pixel critic (--init: its own)")
      ->capture_default_str();
  sub.add_flag("--json", a.json,
               "Print one JSON object with the config, NTK before/after, "
               "and the per-epoch history");
}

// The parsed options and the experience's task preset, by resolve_hyperparameters()'s rule.
// Returns whether a preset was applied.
bool resolve_pretrain_config(PretrainArgs& a, const std::string& task, bool pixels = false) {
  auto& c = a.c;
  try {
    c.hidden = nn::parse_widths(a.hidden);
    c.activation = nn::parse_activation(a.activation);
    c.objective = pretrain::parse_objective(a.objective);
    c.precision = pretrain::parse_precision(a.precision);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("pretrain: ") + e.what());
  }
  pretrain::ExplicitHyperparameters given;
  if (a.a->count()) given.a = c.a;
  if (a.b->count()) given.b = c.b;
  if (a.mu->count()) given.mu = c.mu;
  if (a.lr->count()) given.lr = c.lr;
  if (a.epochs->count()) given.epochs = c.epochs;
  if (a.batch->count()) given.batch = c.batch;
  if (a.num_u->count()) given.num_u = c.num_u;
  // Pixel critics: the paper's mu 1e-4, a = b = 1 for every task, SAC-AE's batch of 128; the
  // task presets (Table A.1) are those of state critics.
  if (pixels && !given.batch) given.batch = 128;
  bool preset = false;
  try {
    preset = pretrain::resolve_hyperparameters(task, given, c, !a.no_preset && !pixels);
    c.validate();
  } catch (const std::invalid_argument& err) {
    throw UsageError(std::string("pretrain: ") + err.what());
  }
  return preset;
}

void print_pretrain_plan(const pretrain::Experience& e, const pretrain::PretrainConfig& c,
                         bool preset) {
  std::fprintf(stderr,
               "pretrain: %s, %lld transitions, %lld pairs; %s%s a %g b %g mu %g lr %g, %d "
               "epochs, batch %d, %d U per step, %s precision, objective %s\n",
               e.task.c_str(), static_cast<long long>(e.num_transitions()),
               static_cast<long long>(e.num_pairs()), preset ? "preset " : "",
               preset ? ("config/tasks/" + e.task + ".yaml,").c_str() : "", c.a, c.b, c.mu, c.lr,
               c.epochs, c.batch, c.num_u, c.use_double() ? "double" : "float",
               pretrain::to_string(c.objective).c_str());
}

void print_epoch(const pretrain::EpochProgress& p) {
  std::fprintf(stderr,
               "epoch %3d/%d  Q1: J %11.5g diag %10.4g |off| %10.4g   Q2: J %11.5g diag "
               "%10.4g |off| %10.4g   %7.1f s\n",
               p.epoch, p.epochs, p.heads[0].j, p.heads[0].mean_diagonal,
               p.heads[0].mean_abs_off_diagonal, p.heads[1].j, p.heads[1].mean_diagonal,
               p.heads[1].mean_abs_off_diagonal, p.seconds);
}

void print_pretrain_result(const pretrain::PretrainResult& r, bool json) {
  if (json) {
    std::printf("%s\n", pretrain::to_json(r).dump(2).c_str());
    return;
  }
  print_metrics_header();
  for (std::size_t h = 0; h < 2; ++h) {
    print_metrics_row("Q" + std::to_string(h + 1) + " before", r.before[h]);
    print_metrics_row("Q" + std::to_string(h + 1) + " after", r.after[h]);
  }
  std::printf("pretrain: NTK probe %s\n", r.probe.c_str());
  std::printf("pretrain: %lld steps per head in %.1f s -> %s\n",
              static_cast<long long>(r.steps_per_head), r.seconds, r.checkpoint.c_str());
}

void finish_pretrain(const pretrain::PretrainResult& r, bool json) {
  print_pretrain_result(r, json);
  if (r.status == pretrain::PretrainResult::Status::kCancelled) {
    std::fprintf(stderr, "pretrain: %s\n", r.message.c_str());
    throw CLI::RuntimeError(kExitInterrupted);
  }
  if (!r.ok()) throw std::runtime_error(r.message);
}

void add_pretrain(CLI::App& app) {
  auto a = std::make_shared<PretrainArgs>();
  auto* sub = app.add_subcommand(
      "pretrain", "Unsupervised critic pretraining (Algorithm 1) of both heads of a double critic");
  add_pretrain_options(*sub, *a);
  sub->callback([a] {
    require_writable_output("pretrain", "--out", a->c.out_path);
    if (a->threads > 0) nn::set_num_threads(a->threads);
    if (!bag::has_frames(a->bags.front())) {
      const pretrain::Experience e = load_bags(a->bags, a->topic, a->cap, a->c.task);
      const bool preset = resolve_pretrain_config(*a, e.task);
      print_pretrain_plan(e, a->c, preset);
      pretrain::PretrainResult r;
      try {
        r = pretrain::pretrain(e, a->c, print_epoch, &g_interrupted);
      } catch (const std::invalid_argument& err) {
        throw UsageError(std::string("pretrain: ") + err.what());
      }
      finish_pretrain(r, a->json);
      return;
    }
    // A pixel bag: SAC+AE's pixel critic, every parameter pretrained (encoder included).
    if (!a->c.init_path.empty()) {
      const auto spec = pixel_critic_spec(a->c.init_path, a->bags.front() + " is a pixel bag");
      a->frame_stack = spec.frame_stack;
      a->image_size = spec.image_size;
    }
    const pretrain::PixelExperience e =
        load_pixel_bags(a->bags, a->topic, a->cap, a->c.task, a->frame_stack, a->image_size);
    const bool preset = resolve_pretrain_config(*a, e.states.task, true);
    print_pretrain_plan(e.states, a->c, preset);
    std::fprintf(stderr, "pretrain: pixel critic, %d frames of %dx%d, %lld frames in the bags\n",
                 e.frame_stack, e.frame.width, e.frame.height,
                 static_cast<long long>(e.num_frames()));
    pretrain::PretrainResult r;
    try {
      r = pretrain::pretrain_pixels(e, a->c, print_epoch, &g_interrupted);
    } catch (const std::invalid_argument& err) {
      throw UsageError(std::string("pretrain: ") + err.what());
    }
    finish_pretrain(r, a->json);
  });
}

// ---- ntk ------------------------------------------------------------------------------------

// --csv FILE for critic i of n: FILE itself for one critic, FILE_<i+1> (before the extension) for
// several.
std::string csv_path(std::string path, std::size_t i, std::size_t n) {
  if (n == 1) return path;
  const auto dot = path.rfind('.');
  const std::string suffix = "_" + std::to_string(i + 1);
  return dot == std::string::npos ? path + suffix : path.insert(dot, suffix);
}

struct NtkArgs {
  std::vector<std::string> critics, bags;
  std::string probe, topic, csv, png;
  int n = 64, head = 1, cell = 0;
  std::int64_t shuffle = 0;
  double gamma = 0.99, delta = 0.01;
  bool json = false;
};

// `ntk` on pixel critics: the NTK over every parameter of a head (pixel_ntk), on frame stacks
// of a pixel bag built for the first critic's frame stack and image size.
void pixel_ntk(const NtkArgs& a) {
  if (a.bags.empty()) throw UsageError("ntk: a pixel critic needs --bag PIXELBAG, not --probe");
  std::vector<std::unique_ptr<pretrain::PixelCritic<float>>> critics;
  for (const auto& path : a.critics) {
    const auto spec = pixel_critic_spec(path, "--critic " + a.critics.front() + " is one");
    critics.push_back(pretrain::load_pixel_critic<float>(path));
    const auto& first = critics.front()->spec();
    if (spec.frame_stack != first.frame_stack || spec.image_size != first.image_size)
      throw UsageError(path + ": " + std::to_string(spec.frame_stack) + " frames of " +
                       std::to_string(spec.image_size) + " pixels, " + a.critics.front() +
                       " takes " + std::to_string(first.frame_stack) + " of " +
                       std::to_string(first.image_size));
  }
  if (!bag::has_frames(a.bags.front()))
    throw UsageError(a.critics.front() + " is a pixel critic, " + a.bags.front() +
                     " has no frames (a state bag: `ntk_sac collect --pixels` records them)");
  const auto& spec = critics.front()->spec();
  const pretrain::PixelExperience e =
      load_pixel_bags(a.bags, a.topic, 0, "", spec.frame_stack, spec.image_size);
  const auto rows = pretrain::probe_indices(e.states, a.n, a.shuffle);
  nn::MatrixF obs(Eigen::Index(rows.size()), e.observation_size());
  nn::MatrixF action(Eigen::Index(rows.size()), e.states.action_dim);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    e.observation(rows[i], obs.row(Eigen::Index(i)).data());
    action.row(Eigen::Index(i)) = e.states.state_action.row(rows[i]).tail(e.states.action_dim);
  }
  const std::string probe = pretrain::describe_probe(e.states, a.n, a.shuffle);
  std::vector<nn::MatrixD> kernels;
  nlohmann::json out = nlohmann::json::array();
  if (!a.json) std::printf("pairs: %s (frame stacks)\n", probe.c_str());
  if (!a.json) print_metrics_header();
  for (std::size_t i = 0; i < critics.size(); ++i) {
    auto& c = *critics[i];
    if (const auto t = c.metadata.find("task"); t != c.metadata.end() && t->second != e.states.task)
      throw UsageError(a.critics[i] + ": critic of task " + t->second +
                       " (its metadata), the bag " + "is of task " + e.states.task);
    if (c.spec().action_dim != e.states.action_dim)
      throw UsageError(a.critics[i] + ": critic for action " + std::to_string(c.spec().action_dim) +
                       ", the bag has action " + std::to_string(e.states.action_dim));
    kernels.push_back(pretrain::pixel_ntk(c, a.head - 1, obs, action));
    const auto m = pretrain::ntk_metrics(kernels.back(), a.gamma, a.delta);
    if (a.json) {
      auto j = pretrain::to_json(m);
      j["critic"] = a.critics[i];
      j["head"] = a.head;
      j["probe"] = probe;
      out.push_back(j);
    } else {
      print_metrics_row(a.critics[i], m);
    }
    if (!a.csv.empty())
      pretrain::write_kernel_csv(csv_path(a.csv, i, a.critics.size()), kernels.back());
  }
  if (!a.png.empty()) tasks::write_png(a.png, pretrain::kernel_heatmap(kernels, a.cell));
  if (a.json) std::printf("%s\n", (out.size() == 1 ? out[0] : out).dump(2).c_str());
}

void add_ntk(CLI::App& app) {
  using Args = NtkArgs;
  auto a = std::make_shared<Args>();
  auto* sub = app.add_subcommand(
      "ntk",
      "Empirical value NTK of a critic head on state-action pairs of a bag: metrics, CSV, "
      "heatmap");
  sub->add_option("--critic", a->critics,
                  "Critic file(s); several give side-by-side heatmap panels on the same pairs")
      ->required();
  auto* bag = sub->add_option("--bag", a->bags, "Experience bag(s)");
  sub->add_option("--probe", a->probe,
                  "An NTK probe file instead of bags (a run's ntk_probe.safetensors): all its "
                  "pairs, as the run's ntk.csv measured them")
      ->excludes(bag);
  sub->add_option("--topic", a->topic,
                  "Topic in the bags (default: every ntk_sac/Transition topic, e.g. the "
                  "`transition` of rosbag record)");
  sub->add_option("--n", a->n, "Number of state-action pairs")->capture_default_str();
  sub->add_option("--head", a->head, "Q head: 1 or 2")->capture_default_str();
  sub->add_option("--shuffle", a->shuffle,
                  "Sample the pairs with this seed across the whole experience (as `pretrain "
                  "--probe-seed`); -1: the first n")
      ->capture_default_str();
  sub->add_option("--gamma", a->gamma, "Discount of Theorem 1's condition (7)")
      ->capture_default_str();
  sub->add_option("--delta", a->delta, "Threshold of the effective rank srank_delta")
      ->capture_default_str();
  sub->add_option("--csv", a->csv, "Write K as CSV (several critics: FILE_1.csv, FILE_2.csv...)");
  sub->add_option("--png", a->png, "Write a heatmap (viridis, one panel per critic, colour bar)");
  sub->add_option("--cell", a->cell, "Pixels per kernel entry in the PNG (0: ~512 px panels)");
  sub->add_flag("--json", a->json, "Print JSON");
  sub->callback([a] {
    if (a->head != 1 && a->head != 2) throw UsageError("ntk: --head must be 1 or 2");
    if (a->n <= 0) throw UsageError("ntk: --n must be positive");
    if (!a->png.empty()) require_writable_output("ntk", "--png", a->png);
    for (std::size_t i = 0; i < a->critics.size() && !a->csv.empty(); ++i)
      require_writable_output("ntk", "--csv", csv_path(a->csv, i, a->critics.size()));
    if (a->bags.empty() == a->probe.empty()) throw UsageError("ntk: give --bag or --probe");
    if (pretrain::is_pixel_critic_file(a->critics.front())) {
      pixel_ntk(*a);
      return;
    }
    nn::MatrixD x;
    int obs_dim = 0, action_dim = 0;
    std::string probe, task;
    if (!a->probe.empty()) {
      try {
        const sac::NtkProbe p = sac::load_ntk_probe(a->probe);
        x = p.state_action();
        obs_dim = int(p.obs.cols());
        action_dim = int(p.action.cols());
        task = p.task;
        probe = "all " + std::to_string(p.size()) + " of the probe file " + a->probe;
      } catch (const nn::CheckpointError& err) {
        throw UsageError(err.what());
      }
    } else {
      const pretrain::Experience e = load_bags(a->bags, a->topic, 0, "");
      x = pretrain::gather_rows<double>(e.state_action,
                                        pretrain::probe_indices(e, a->n, a->shuffle));
      obs_dim = e.obs_dim;
      action_dim = e.action_dim;
      task = e.task;
      probe = pretrain::describe_probe(e, a->n, a->shuffle);
    }
    std::vector<nn::MatrixD> kernels;
    nlohmann::json out = nlohmann::json::array();
    if (!a->json) std::printf("pairs: %s\n", probe.c_str());
    if (!a->json) print_metrics_header();
    for (std::size_t i = 0; i < a->critics.size(); ++i) {
      pretrain::DoubleCritic<double> c;
      try {
        c = pretrain::load_critic<double>(a->critics[i]);
      } catch (const nn::CheckpointError& err) {
        throw UsageError(err.what());
      }
      // Same dimensions are not the same task: a critic file that names its task must match.
      if (const auto t = c.metadata.find("task"); t != c.metadata.end() && t->second != task)
        throw UsageError(a->critics[i] + ": critic of task " + t->second + " (its metadata), the " +
                         (a->probe.empty() ? "bag" : "probe") + " is of task " + task);
      if (c.spec.obs_dim != obs_dim || c.spec.action_dim != action_dim)
        throw UsageError(a->critics[i] + ": critic for obs " + std::to_string(c.spec.obs_dim) +
                         " + action " + std::to_string(c.spec.action_dim) + ", the " +
                         (a->probe.empty() ? "bag" : "probe") + " has obs " +
                         std::to_string(obs_dim) + " + action " + std::to_string(action_dim));
      kernels.push_back(pretrain::ntk(c.q[std::size_t(a->head - 1)], x));
      const auto m = pretrain::ntk_metrics(kernels.back(), a->gamma, a->delta);
      if (a->json) {
        auto j = pretrain::to_json(m);
        j["critic"] = a->critics[i];
        j["head"] = a->head;
        j["probe"] = probe;
        out.push_back(j);
      } else {
        print_metrics_row(a->critics[i], m);
      }
      if (!a->csv.empty())
        pretrain::write_kernel_csv(csv_path(a->csv, i, a->critics.size()), kernels.back());
    }
    if (!a->png.empty()) tasks::write_png(a->png, pretrain::kernel_heatmap(kernels, a->cell));
    if (a->json) std::printf("%s\n", (out.size() == 1 ? out[0] : out).dump(2).c_str());
  });
}

}  // namespace

void add_pretrain_commands(CLI::App& app) {
  add_collect(app);
  add_pretrain(app);
  add_ntk(app);
}

}  // namespace ntk_sac::cli
