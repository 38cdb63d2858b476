// SAC update step (critic, actor, temperature, target) on a fixed batch, as
// bench/pytorch_sac_update.py times PyTorch's; bench/compare_pytorch.sh runs both side by side.
// Shapes are walker's (obs 24, action 6). Counters: heap allocations per iteration (must be 0).
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cstdlib>
#include <random>

#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/encoder.h"
#include "ntk_sac/sac/agent.h"
#include "ntk_sac/support/allocation_counter.h"

namespace ntk_sac::sac {
namespace {

constexpr int kObs = 24, kAct = 6;

struct Fixture {
  // fourier: FFN's walker_run networks, LFF first layers of 40 features per input (critic 1200 on
  // obs + action, actor 960 on obs), scale 1e-3.
  Fixture(int hidden, int batch, bool parallel, bool fourier = false) {
    SacConfig c;
    c.hidden = {hidden, hidden};
    if (fourier) {
      c.critic_features = c.actor_features = nn::FeatureKind::kLff;
      c.fourier_scale = c.actor_fourier_scale = 1e-3;
    }
    c.batch_size = batch;
    c.replay_capacity = 20000;
    c.num_seed_steps = 0;
    c.parallel_critics = parallel;
    agent = std::make_unique<SacAgent>(kObs, kAct, c, 1, 1000);
    b.resize(batch, kObs, kAct);
    std::mt19937_64 rng(2);
    std::normal_distribution<float> n01;
    for (auto* m : {&b.obs, &b.next_obs, &b.reward})
      for (int i = 0; i < m->size(); ++i) m->data()[i] = n01(rng);
    for (int i = 0; i < b.action.size(); ++i) b.action.data()[i] = std::tanh(n01(rng));
    b.not_done.setOnes();
    next_eps.resize(batch, kAct);
    eps.resize(batch, kAct);
    // A replay buffer with episodes of 1000 steps, for the sampled variant.
    std::vector<float> o(kObs), o2(kObs), a(kAct);
    for (int t = 0; t < 20000; ++t) {
      for (auto& v : o2) v = n01(rng);
      for (auto& v : a) v = std::tanh(n01(rng));
      agent->observe(o.data(), a.data(), 1.f, o2.data(), false);
      o = o2;
    }
  }
  void step(std::int64_t t) {
    fill_normal(next_eps.data(), std::size_t(next_eps.size()), rng);
    fill_normal(eps.data(), std::size_t(eps.size()), rng);
    agent->update_on(b, next_eps, eps, t, stats);
  }
  std::unique_ptr<SacAgent> agent;
  Batch b;
  nn::MatrixF next_eps, eps;
  Rng rng{3};
  UpdateStats stats;
};

long minor_faults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

struct HotLoopCounts {
  std::uint64_t allocations = support::allocation_count();
  long faults = minor_faults();
};

// Heap allocations and page faults (first touches of memory) per iteration after warm-up.
void report_hot_loop(benchmark::State& state, const HotLoopCounts& before) {
  state.counters["allocs_per_iter"] = benchmark::Counter(
      double(support::allocation_count() - before.allocations), benchmark::Counter::kAvgIterations);
  state.counters["faults_per_iter"] = benchmark::Counter(double(minor_faults() - before.faults),
                                                         benchmark::Counter::kAvgIterations);
}

// Args: hidden, batch, threads, parallel critics (0/1).
void BM_Update(benchmark::State& state) {
  nn::set_num_threads(int(state.range(2)));
  Fixture f(int(state.range(0)), int(state.range(1)), state.range(3) != 0);
  std::int64_t t = 0;
  for (int i = 0; i < 3; ++i) f.step(t++);  // warm-up: buffers sized
  const HotLoopCounts before;
  for (auto _ : state) f.step(t++);
  report_hot_loop(state, before);
}

// BM_Update with FFN's Fourier-feature critic and actor (bench/compare_pytorch_fourier.sh).
void BM_UpdateFourier(benchmark::State& state) {
  nn::set_num_threads(int(state.range(2)));
  Fixture f(int(state.range(0)), int(state.range(1)), state.range(3) != 0, true);
  std::int64_t t = 0;
  for (int i = 0; i < 3; ++i) f.step(t++);
  const HotLoopCounts before;
  for (auto _ : state) f.step(t++);
  report_hot_loop(state, before);
}

// The same with the batch sampled from the replay buffer, as in training.
void BM_UpdateSampled(benchmark::State& state) {
  nn::set_num_threads(int(state.range(2)));
  Fixture f(int(state.range(0)), int(state.range(1)), state.range(3) != 0);
  std::int64_t t = 0;
  for (int i = 0; i < 3; ++i) f.agent->update(t++);
  const HotLoopCounts before;
  for (auto _ : state) f.agent->update(t++);
  report_hot_loop(state, before);
}

void BM_CriticGradients(benchmark::State& state) {
  nn::set_num_threads(int(state.range(2)));
  Fixture f(int(state.range(0)), int(state.range(1)), state.range(3) != 0);
  f.step(0);
  for (auto _ : state) f.agent->compute_critic_gradients(f.b, f.next_eps, f.stats);
}

void BM_ActorGradients(benchmark::State& state) {
  nn::set_num_threads(int(state.range(2)));
  Fixture f(int(state.range(0)), int(state.range(1)), state.range(3) != 0);
  f.step(0);
  for (auto _ : state) f.agent->compute_actor_gradients(f.b, f.eps, f.stats);
}

void BM_TargetUpdate(benchmark::State& state) {
  nn::set_num_threads(int(state.range(2)));
  Fixture f(int(state.range(0)), int(state.range(1)), false);
  for (auto _ : state) f.agent->soft_update_target();
}

void BM_Act(benchmark::State& state) {
  nn::set_num_threads(1);
  Fixture f(int(state.range(0)), 16, false);
  std::vector<float> obs(kObs, 0.1f), action(kAct);
  for (auto _ : state) f.agent->act(obs.data(), false, action.data());
}

// The pixel encoder (9 x 84 x 84 -> 50) forward and backward with weight and input gradients, as
// a critic update of pixel SAC runs it; args: batch, threads. GFLOP/s counts the products only.
void BM_PixelEncoder(benchmark::State& state) {
  nn::set_num_threads(int(state.range(1)));
  auto net = nn::make_pixel_encoder<float>({});
  Rng rng(4);
  net.initialize(nn::Init::kOrthogonal, rng);
  const int batch = int(state.range(0));
  nn::MatrixF pixels = nn::MatrixF::Random(batch, net.in_features()).array().abs();
  const nn::MatrixF grad = nn::MatrixF::Random(batch, net.out_features());
  double flops = 0;  // per image: 2 P K F forward, twice that backward (weights and inputs)
  for (int i = 0; i < net.num_layers(); ++i)
    if (const auto* conv = dynamic_cast<const nn::Conv2d<float>*>(&net.layer(i))) {
      const auto in = conv->input_shape(), out = conv->output_shape();
      flops += 6.0 * out.height * out.width * in.channels * 9 * out.channels;
    }
  net.forward(pixels);
  net.backward(grad, true, true, false);
  const HotLoopCounts before;
  for (auto _ : state) {
    net.forward(pixels);
    net.backward(grad, true, true, false);
  }
  report_hot_loop(state, before);
  state.counters["GFLOP/s"] = benchmark::Counter(flops * batch * 1e-9 * double(state.iterations()),
                                                 benchmark::Counter::kIsRate);
  nn::set_num_threads(1);
}

void shapes(benchmark::internal::Benchmark* b) {
  b->Args({1024, 1024, 2, 0})->Args({1024, 1024, 2, 1})->Args({1024, 1024, 1, 0});
  b->Args({256, 256, 1, 0});
  b->Args({256, 256, 2, 1})->Args({256, 256, 2, 0});
  b->ArgNames({"hidden", "batch", "threads", "parallel"})->Unit(benchmark::kMillisecond);
  b->Repetitions(5)->ReportAggregatesOnly(true)->UseRealTime();
}

BENCHMARK(BM_Update)->Apply(shapes);
BENCHMARK(BM_UpdateSampled)->Apply(shapes);
BENCHMARK(BM_UpdateFourier)
    ->Args({1024, 1024, 2, 1})
    ->Args({1024, 1024, 1, 0})
    ->ArgNames({"hidden", "batch", "threads", "parallel"})
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true)
    ->UseRealTime();
BENCHMARK(BM_CriticGradients)->Apply(shapes);
BENCHMARK(BM_ActorGradients)->Apply(shapes);
BENCHMARK(BM_TargetUpdate)
    ->Args({1024, 1024, 2, 0})
    ->Args({256, 256, 1, 0})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_PixelEncoder)
    ->Args({128, 1})
    ->Args({128, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Act)->Arg(1024)->Arg(256)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace ntk_sac::sac

BENCHMARK_MAIN();
