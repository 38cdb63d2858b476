// Pretraining and NTK costs (Google Benchmark; `make benchmarks`, run by hand, never by tests),
// side by side on one batch of walker-shaped pairs (obs 24, action 6: x = (s, a), x' = (s', a')):
//   (a) BM_PretrainStep: one J_SUR step of both heads (Algorithm 1, mu 1e-4)
//   (b) BM_CriticSgdStep: one plain critic SGD regression step of both heads on x
//   (c) BM_SacCriticSgdStep: one SAC critic step as pytorch_sac's update_critic, with SGD
//   (d) BM_ExactStep: one exact-objective (Eq. 9) step of both heads, batched gradient
//       (BM_ExactStepPerPair: the per-pair reference path, small batches only)
//   (e) BM_Ntk: the NTK of n pairs of one head
// The speed budget (docs/pretraining.md): (a) <= 3x (b). Medians of 5 repetitions, one thread:
//   bench_pretrain --benchmark_filter='threads:1' --benchmark_repetitions=5
//                  --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <random>

#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/optim.h"
#include "ntk_sac/pretrain/critic_io.h"
#include "ntk_sac/pretrain/ntk.h"
#include "ntk_sac/pretrain/objective.h"
#include "ntk_sac/sac/agent.h"

namespace {

using namespace ntk_sac;

constexpr int kObs = 24, kAct = 6;  // walker

pretrain::CriticSpec spec(int hidden) {
  pretrain::CriticSpec s;
  s.obs_dim = kObs;
  s.action_dim = kAct;
  s.hidden = {hidden, hidden};
  return s;
}

// The batch [x; x'] of 2B state-action rows, entries U(-1, 1), the same for every benchmark.
template <typename T>
nn::Matrix<T> pairs(int batch) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  nn::Matrix<T> x2(2 * batch, kObs + kAct);
  for (Eigen::Index i = 0; i < x2.size(); ++i) x2.data()[i] = T(u(rng));
  return x2;
}

// Args: hidden, batch, threads.
void configure(benchmark::internal::Benchmark* b) {
  b->Args({1024, 1024, 1})->Args({1024, 1024, 2})->Args({256, 256, 1});
  b->ArgNames({"hidden", "batch", "threads"})->Unit(benchmark::kMillisecond)->UseRealTime();
}

// (b) The supervised baseline: MSE regression of both heads on x, one SGD step.
void BM_CriticSgdStep(benchmark::State& state) {
  nn::set_num_threads(int(state.range(2)));
  auto c = pretrain::make_critic<float>(spec(int(state.range(0))), 1);
  const int batch = int(state.range(1));
  const nn::MatrixF x = pairs<float>(batch).topRows(batch);
  const nn::MatrixF y = nn::MatrixF::Random(batch, 1);
  nn::Sgd<float> sgd(1e-4);
  nn::MatrixF g(batch, 1);
  auto step = [&] {
    for (auto& q : c.q) {
      q.zero_grad();
      g = (q.forward(x) - y) * (2.0f / float(batch));
      q.backward(g, true, false);
      sgd.step(q.parameters(),
               nn::ConstVectorMap<float>(q.gradients().data(), q.gradients().size()));
    }
  };
  step();  // warm-up: first touch of the layer buffers, not timed (runs here are few iterations)
  for (auto _ : state) step();
}
BENCHMARK(BM_CriticSgdStep)->Apply(configure);

// (c) SAC's critic update as pytorch_sac's update_critic does it, on the same (s, a, s'): a' and
// log pi(a'|s') from the actor on s' (fresh noise), the target critic's two heads on (s', a'),
// y = r + gamma (min(Q1', Q2') - alpha log pi), the TD loss forward and backward of both heads
// (SacAgent::compute_critic_gradients), then an SGD step on the critic (pytorch_sac uses Adam;
// SGD keeps the optimiser the same as (a) and (b)). The actor has the critic's widths, as
// pytorch_sac's hidden_dim.
void BM_SacCriticSgdStep(benchmark::State& state) {
  nn::set_num_threads(int(state.range(2)));
  const int hidden = int(state.range(0)), batch = int(state.range(1));
  sac::SacConfig cfg;
  cfg.hidden = {hidden, hidden};
  cfg.batch_size = batch;
  cfg.replay_capacity = batch;
  cfg.num_seed_steps = 0;
  sac::SacAgent agent(kObs, kAct, cfg, 1, 1000);
  const nn::MatrixF x2 = pairs<float>(batch);
  sac::Batch b;
  b.resize(batch, kObs, kAct);
  b.obs = x2.topRows(batch).leftCols(kObs);
  b.action = x2.topRows(batch).rightCols(kAct);
  b.next_obs = x2.bottomRows(batch).leftCols(kObs);
  b.reward = nn::MatrixF::Random(batch, 1);
  b.not_done.setOnes();
  sac::Rng rng(5);
  nn::MatrixF next_eps(batch, kAct);
  nn::Sgd<float> sgd(1e-4);
  sac::UpdateStats stats;
  auto step = [&] {
    sac::fill_normal(next_eps.data(), std::size_t(next_eps.size()), rng);
    agent.compute_critic_gradients(b, next_eps, stats);
    auto& critic = agent.critic();
    sgd.step(critic.parameters(),
             nn::ConstVectorMap<float>(critic.gradients().data(), critic.gradients().size()));
  };
  step();  // warm-up
  for (auto _ : state) step();
}
BENCHMARK(BM_SacCriticSgdStep)->Apply(configure);

// (a) One Algorithm 1 step of both heads: U draw, J_SUR gradient on [x; x'] (2B rows), ascent.
template <typename T>
void BM_PretrainStep(benchmark::State& state) {
  nn::set_num_threads(int(state.range(2)));
  auto c = pretrain::make_critic<T>(spec(int(state.range(0))), 1);
  const int batch = int(state.range(1));
  const auto x2 = pairs<T>(batch);
  std::vector<pretrain::SurrogateObjective<T>> obj{pretrain::SurrogateObjective<T>(c.q[0]),
                                                   pretrain::SurrogateObjective<T>(c.q[1])};
  pretrain::GaussianSource gauss(1);
  nn::Vector<T> u(Eigen::Index(c.q[0].num_parameters())), grad;
  auto step = [&] {
    for (int h = 0; h < 2; ++h) {
      gauss.fill(u);
      obj[std::size_t(h)].evaluate(c.q[std::size_t(h)], x2, u, {1, 1, 1e-4}, grad);
      c.q[std::size_t(h)].parameters() += T(1e-12) * grad;
    }
  };
  step();  // warm-up, as in BM_CriticSgdStep: allocation-free and fault-free from here on
  for (auto _ : state) step();
}
BENCHMARK_TEMPLATE(BM_PretrainStep, float)->Apply(configure);
BENCHMARK_TEMPLATE(BM_PretrainStep, double)->Apply(configure);

// (d) One exact-objective (Eq. 9) step of both heads, in double (ExactObjective's precision).
template <bool kPerPair>
void BM_ExactStep(benchmark::State& state) {
  nn::set_num_threads(int(state.range(2)));
  auto c = pretrain::make_critic<double>(spec(int(state.range(0))), 1);
  const int batch = int(state.range(1));
  const auto x2 = pairs<double>(batch);
  std::vector<pretrain::ExactObjective> obj{pretrain::ExactObjective(c.q[0]),
                                            pretrain::ExactObjective(c.q[1])};
  nn::VectorD grad;
  auto step = [&] {
    for (std::size_t h = 0; h < 2; ++h) {
      if (kPerPair)
        obj[h].evaluate_per_pair(c.q[h], x2, {1, 1, 0}, grad);
      else
        obj[h].evaluate(c.q[h], x2, {1, 1, 0}, grad);
      c.q[h].parameters() += 1e-12 * grad;
    }
  };
  step();  // warm-up
  for (auto _ : state) step();
}
BENCHMARK_TEMPLATE(BM_ExactStep, false)->Apply(configure)->Args({1024, 16, 1})->Args({256, 16, 1});
// The per-pair path is linear in the batch: small batches only (scale to 1024).
BENCHMARK_TEMPLATE(BM_ExactStep, true)
    ->Args({1024, 16, 1})
    ->Args({256, 16, 1})
    ->ArgNames({"hidden", "batch", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// (e) The empirical NTK of one head on n pairs (Jacobian-free), in double as `ntk_sac ntk` does.
void BM_Ntk(benchmark::State& state) {
  nn::set_num_threads(int(state.range(2)));
  auto c = pretrain::make_critic<double>(spec(int(state.range(0))), 1);
  const nn::MatrixD x = pairs<double>(int(state.range(1))).topRows(state.range(1));
  for (auto _ : state) benchmark::DoNotOptimize(pretrain::ntk(c.q[0], x));
}
BENCHMARK(BM_Ntk)
    ->Args({1024, 256, 1})
    ->Args({1024, 256, 2})
    ->Args({256, 256, 1})
    ->ArgNames({"hidden", "n", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_GaussianFill(benchmark::State& state) {
  pretrain::GaussianSource g(1);
  nn::VectorD u(state.range(0));
  for (auto _ : state) {
    g.fill(u);
    benchmark::DoNotOptimize(u.data());
  }
}
BENCHMARK(BM_GaussianFill)->Arg(1 << 20)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
