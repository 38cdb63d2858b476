// `ntk_sac bench ...`: medians of the core's hot loops, with heap allocations counted.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <random>
#include <vector>

#include "commands.h"
#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/conv.h"
#include "ntk_sac/nn/encoder.h"
#include "ntk_sac/nn/mlp.h"
#include "ntk_sac/sac/pixel_agent.h"
#include "ntk_sac/support/allocation_counter.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::cli {
namespace {

struct Timing {
  double median_ms = 0, min_ms = 0;
  std::uint64_t allocations = 0;  // inside the timed repetitions
};

// Runs fn `warmup` times, then `reps` timed times; counts allocations of the timed ones.
Timing time_it(const std::function<void()>& fn, int warmup, int reps) {
  for (int i = 0; i < warmup; ++i) fn();
  std::vector<double> ms(static_cast<std::size_t>(reps));
  const auto allocs_before = support::allocation_count();
  for (int i = 0; i < reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    fn();
    ms[std::size_t(i)] =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  Timing t;
  t.allocations = support::allocation_count() - allocs_before;
  std::sort(ms.begin(), ms.end());
  t.median_ms = ms[ms.size() / 2];
  t.min_ms = ms.front();
  return t;
}

// The machine's FP32 peak on `threads` threads, GFLOP/s: independent chains of vector FMAs (no
// memory traffic), as wide as this build's instruction set (-march), best of 5 timings.
double measured_fma_peak(int threads) {
  using Lanes = float __attribute__((vector_size(64)));  // one AVX-512 register, or two of AVX2
  constexpr int kChains = 16;  // covers the FMA latency times the FMA units' throughput
  constexpr int kLanes = int(sizeof(Lanes) / sizeof(float));
  constexpr long kIterations = 4'000'000;
  double best = 0;
  for (int rep = 0; rep < 5; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    float sink = 0;
#pragma omp parallel num_threads(threads) reduction(+ : sink)
    {
      Lanes acc[kChains];
      Lanes mul, add;
      for (int i = 0; i < kLanes; ++i) {
        mul[i] = 0.9999999f;
        add[i] = 1e-7f * float(i + 1);
      }
      for (int c = 0; c < kChains; ++c) acc[c] = add * float(c);
      for (long it = 0; it < kIterations; ++it) {
        for (int c = 0; c < kChains; ++c) acc[c] = acc[c] * mul + add;  // contracted to an FMA
      }
      for (int c = 0; c < kChains; ++c)
        for (int i = 0; i < kLanes; ++i) sink += acc[c][i];
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    volatile float keep = sink;
    static_cast<void>(keep);
    best = std::max(best, 2.0 * kChains * kLanes * double(kIterations) * threads / s / 1e9);
  }
  return best;
}

void bench_mlp(int hidden, int depth, int batch, int in, int threads, int reps, double peak) {
  nn::set_num_threads(threads);
  nn::MlpSpec spec;
  spec.input_dim = in;
  spec.hidden.assign(std::size_t(depth), hidden);
  spec.output_dim = 1;
  auto net = nn::make_mlp<float>(spec);
  std::mt19937_64 rng(1);
  net.initialize(nn::Init::kOrthogonal, rng);
  nn::MatrixF x = nn::MatrixF::Random(batch, in);
  nn::MatrixF g = nn::MatrixF::Ones(batch, 1);
  const auto t = time_it(
      [&] {
        net.zero_grad();
        net.forward(x);
        net.backward(g, true, false);
      },
      5, reps);
  // Forward 2*B*in*out per Linear; backward twice that, minus the unneeded dX of layer 0.
  double flops = 0;
  for (int i = 0; i < net.num_layers(); ++i)
    if (net.layer(i).num_parameters()) {
      const double f = 2.0 * batch * net.layer(i).in_features() * net.layer(i).out_features();
      flops += i == 0 ? 2 * f : 3 * f;
    }
  const double gflops = flops / (t.median_ms * 1e-3) / 1e9;
  std::printf(
      "mlp fwd+bwd  hidden %4d x %d  batch %4d  in %3d  threads %d: median %8.3f ms  %6.1f "
      "GFLOP/s  (%4.0f%% of %.0f peak)  allocations in timed loop: %llu\n",
      hidden, depth, batch, in, threads, t.median_ms, gflops, 100 * gflops / peak, peak,
      static_cast<unsigned long long>(t.allocations));
}

// SAC-AE's encoder (4 convolutions -> fc 50 -> LayerNorm -> tanh) on a batch of 9x84x84 frame
// stacks: forward, then backward with parameter gradients (no gradient of the frames).
void bench_pixel_encoder(int batch, int threads, int reps, double peak) {
  nn::set_num_threads(threads);
  nn::PixelEncoderSpec spec;
  spec.input = {9, 84, 84};
  auto net = nn::make_pixel_encoder<float>(spec);
  std::mt19937_64 rng(1);
  net.initialize(nn::Init::kPyTorchDefault, rng);
  nn::MatrixF x = nn::MatrixF::Random(batch, spec.input.size());
  nn::MatrixF g = nn::MatrixF::Random(batch, spec.feature_dim);
  const auto timing = time_it(
      [&] {
        net.forward(x);
        net.backward(g, true, false, false);
      },
      2, reps);
  // Forward 2 B out_size patch per convolution and 2 B in out for fc; backward twice that, but for
  // the first convolution's unneeded input gradient.
  double forward = 0, first = 0;
  for (int i = 0; i < net.num_layers(); ++i) {
    const auto* conv = dynamic_cast<const nn::Conv2d<float>*>(&net.layer(i));
    const double f = conv ? 2.0 * batch * conv->out_features() * conv->input_shape().channels * 9
                          : 2.0 * batch * net.layer(i).in_features() * net.layer(i).out_features() *
                                (net.layer(i).num_parameters() > 0);
    if (i == 0) first = f;
    forward += f;
  }
  const double flops = 3 * forward - first;
  const double gflops = flops / (timing.median_ms * 1e-3) / 1e9;
  std::printf(
      "pixel encoder fwd+bwd  batch %d  threads %d: median %8.1f ms  min %8.1f ms  %6.1f GFLOP/s  "
      "(%4.1f GFLOP, %4.0f%% of %.0f peak)  allocations in timed loop: %llu\n",
      batch, threads, timing.median_ms, timing.min_ms, gflops, flops / 1e9, 100 * gflops / peak,
      peak, static_cast<unsigned long long>(timing.allocations));
}

// One SAC+AE update (critic + encoder, actor and alpha on even steps, targets, decoder) at
// pytorch_sac_ae's sizes, on a replay of constant frames (the cost does not depend on them).
void bench_pixel_update(bool decoder, int threads, int reps) {
  nn::set_num_threads(threads);
  sac::PixelSacConfig config;
  config.decoder = decoder;
  config.replay_capacity = 300;
  config.init_steps = 0;
  const std::size_t heap_before = support::heap_bytes();
  sac::PixelSacAgent agent(1, config, 1);
  std::vector<std::uint8_t> frame(std::size_t(config.frame().size()), 100);
  const float action = 0.5f;
  agent.replay().begin_episode(frame.data());
  for (int t = 0; t < 200; ++t) agent.replay().add(&action, 1.f, 1.f, frame.data());
  std::int64_t step = 0;
  const auto t = time_it([&] { agent.update(step++); }, 2, reps);
  // Everything the agent holds once warm (its buffers are made at the first update, then kept).
  const double heap_mb = (double(support::heap_bytes()) - double(heap_before)) / 1e6;
  std::printf(
      "pixel SAC update  batch %d  %s  threads %d: median %8.1f ms  min %8.1f ms  allocations in "
      "timed loop: %llu  agent heap %.0f MB\n",
      config.batch_size, decoder ? "SAC+AE (decoder)" : "decoder none", threads, t.median_ms,
      t.min_ms, static_cast<unsigned long long>(t.allocations), heap_mb);
}

// Stepping with `repeat` physics steps per agent step, then rendering the task's camera once.
void bench_env_render(const std::string& task_name, int repeat, int frames) {
  auto task = tasks::make_task(task_name);
  task->reset(1);
  task->render(84, 84);  // creates the GL context outside the timing
  Eigen::VectorXf action = Eigen::VectorXf::Zero(task->spec().action_dim);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<float> u(-1, 1);
  const auto t0 = std::chrono::steady_clock::now();
  double render_s = 0;
  for (int f = 0; f < frames; ++f) {
    for (int r = 0; r < repeat; ++r) {
      for (int i = 0; i < action.size(); ++i) action[i] = u(rng);
      if (task->step(action).episode_over()) task->reset();
    }
    const auto r0 = std::chrono::steady_clock::now();
    task->render(84, 84);
    render_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - r0).count();
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "%s  action repeat %d  84x84: %.0f agent steps (frames) per second, %.0f control steps "
      "per second, rendering %.2f ms a frame\n",
      task_name.c_str(), repeat, frames / s, frames * repeat / s, 1e3 * render_s / frames);
}

}  // namespace

void add_bench_commands(CLI::App& app) {
  auto* bench = app.add_subcommand("bench", "Benchmarks of the core's hot loops (medians)");
  bench->require_subcommand(1);

  auto* nn_cmd = bench->add_subcommand(
      "nn", "MLP forward+backward GFLOP/s at 1024x2/batch 1024 (2 threads) and 256x2/256 (1)");
  static int reps = 30;
  static double peak1 = 0, peak2 = 0;
  nn_cmd->add_option("--reps", reps, "timed repetitions")->check(CLI::PositiveNumber);
  nn_cmd->add_option("--peak1", peak1,
                     "one-core FP32 peak to compare against, GFLOP/s (default: measured)");
  nn_cmd->add_option("--peak2", peak2,
                     "two-core FP32 peak to compare against, GFLOP/s (default: measured)");
  nn_cmd->callback([] {
    std::printf("gemm backend: %s\n", nn::blas_backend().c_str());
    const double p1 = peak1 > 0 ? peak1 : measured_fma_peak(1);
    const double p2 = peak2 > 0 ? peak2 : measured_fma_peak(2);
    std::printf("FP32 peak: 1 thread %.0f GFLOP/s (%s), 2 threads %.0f GFLOP/s (%s)\n", p1,
                peak1 > 0 ? "given by --peak1" : "measured: FMA loop at this build's vector width",
                p2,
                peak2 > 0 ? "given by --peak2" : "measured: FMA loop at this build's vector width");
    bench_mlp(1024, 2, 1024, 30, 2, reps, p2);
    bench_mlp(1024, 2, 1024, 30, 1, reps, p1);
    bench_mlp(256, 2, 256, 30, 1, reps, p1);
  });

  auto* pixels_cmd = bench->add_subcommand(
      "pixels",
      "SAC+AE update time at batch 128 (84x84, frame stack 3), and env + render frames/s");
  static int pixel_reps = 5;
  static std::string pixel_task = "cartpole_swingup";
  static int pixel_repeat = 8;
  pixels_cmd->add_option("--reps", pixel_reps, "timed updates")->check(CLI::PositiveNumber);
  pixels_cmd->add_option("--task", pixel_task, "task rendered");
  pixels_cmd->add_option("--action-repeat", pixel_repeat, "control steps per frame")
      ->check(CLI::PositiveNumber);
  static bool pixel_quick = false;
  pixels_cmd->add_flag("--quick", pixel_quick,
                       "only the peaks, the encoder and the SAC+AE update (no rendering, no "
                       "decoder none)");
  pixels_cmd->callback([] {
    std::printf("gemm backend: %s\n", nn::blas_backend().c_str());
    const double p1 = measured_fma_peak(1), p2 = measured_fma_peak(2);
    std::printf(
        "FP32 peak (FMA loop at this build's vector width): 1 thread %.0f GFLOP/s, "
        "2 threads %.0f GFLOP/s\n",
        p1, p2);
    {
      nn::Conv2d<float> conv({32, 41, 41}, 32, 3, 1);
      conv.set_layouts(nn::ActivationLayout::kBlocked, nn::ActivationLayout::kBlocked);
      nn::set_num_threads(2);
      std::printf("convolutions: oneDNN %s\n", conv.implementations(128).c_str());
    }
    bench_pixel_encoder(128, 2, pixel_reps, p2);
    bench_pixel_encoder(128, 1, pixel_reps, p1);
    if (!pixel_quick) bench_env_render(pixel_task, pixel_repeat, 200);
    bench_pixel_update(true, 2, pixel_reps);
    if (!pixel_quick) bench_pixel_update(false, 2, pixel_reps);
  });
}

}  // namespace ntk_sac::cli
