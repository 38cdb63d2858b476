// Pretraining and NTK costs (Google Benchmark; `make benchmarks`, run by hand, never by tests):
// one J_SUR step of both heads against one critic SGD step on the same batch (issue 5: <= 3x),
// the exact objective's step, the NTK of 256 pairs, and the U draw. Medians of 5 repetitions:
//   bench_pretrain --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <random>

#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/optim.h"
#include "ntk_sac/pretrain/critic_io.h"
#include "ntk_sac/pretrain/ntk.h"
#include "ntk_sac/pretrain/objective.h"

namespace {

using namespace ntk_sac;

constexpr int kObs = 5, kAct = 1;  // cartpole

pretrain::CriticSpec spec(int hidden) {
  pretrain::CriticSpec s;
  s.obs_dim = kObs;
  s.action_dim = kAct;
  s.hidden = {hidden, hidden};
  return s;
}

template <typename T>
nn::Matrix<T> inputs(int rows) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  nn::Matrix<T> x(rows, kObs + kAct);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = T(u(rng));
  return x;
}

// Args: hidden, batch, threads.
void configure(benchmark::internal::Benchmark* b) {
  b->Args({1024, 1024, 1})->Args({1024, 1024, 2})->Args({256, 1024, 1})->Args({256, 256, 1});
  b->Unit(benchmark::kMillisecond)->UseRealTime();
}

// The supervised baseline: MSE regression of both heads on a batch, one SGD step (what the SAC
// critic update does besides its target computation).
void BM_CriticSgdStep(benchmark::State& state) {
  nn::set_num_threads(int(state.range(2)));
  auto c = pretrain::make_critic<float>(spec(int(state.range(0))), 1);
  const int batch = int(state.range(1));
  const auto x = inputs<float>(batch);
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

// SAC's critic update proper: also the target critic's forward on (s', a') for both heads.
void BM_SacCriticUpdateNoActor(benchmark::State& state) {
  nn::set_num_threads(int(state.range(2)));
  auto c = pretrain::make_critic<float>(spec(int(state.range(0))), 1);
  auto target = c;
  const int batch = int(state.range(1));
  const auto x = inputs<float>(batch), xn = inputs<float>(batch);
  nn::Sgd<float> sgd(1e-4);
  nn::MatrixF g(batch, 1), y(batch, 1);
  for (auto _ : state) {
    y = target.q[0].forward(xn).cwiseMin(target.q[1].forward(xn));
    for (auto& q : c.q) {
      q.zero_grad();
      g = (q.forward(x) - y) * (2.0f / float(batch));
      q.backward(g, true, false);
      sgd.step(q.parameters(),
               nn::ConstVectorMap<float>(q.gradients().data(), q.gradients().size()));
    }
  }
}
BENCHMARK(BM_SacCriticUpdateNoActor)->Apply(configure);

// One Algorithm 1 step of both heads: U draw, J_SUR gradient on [x; x'] (2B rows), ascent.
template <typename T>
void BM_PretrainStep(benchmark::State& state) {
  nn::set_num_threads(int(state.range(2)));
  auto c = pretrain::make_critic<T>(spec(int(state.range(0))), 1);
  const int batch = int(state.range(1));
  const auto x2 = inputs<T>(2 * batch);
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

// The exact objective (Eq. 9): a per-pair loop of Hessian-vector products, so it is measured on
// smaller batches (cost is linear in the batch: scale to 1024).
void BM_ExactStep(benchmark::State& state) {
  nn::set_num_threads(int(state.range(2)));
  auto c = pretrain::make_critic<double>(spec(int(state.range(0))), 1);
  const int batch = int(state.range(1));
  const auto x2 = inputs<double>(2 * batch);
  pretrain::ExactObjective e0(c.q[0]), e1(c.q[1]);
  nn::VectorD grad;
  for (auto _ : state) {
    e0.evaluate(c.q[0], x2, {1, 1, 0}, grad);
    c.q[0].parameters() += 1e-12 * grad;
    e1.evaluate(c.q[1], x2, {1, 1, 0}, grad);
    c.q[1].parameters() += 1e-12 * grad;
  }
}
BENCHMARK(BM_ExactStep)
    ->Args({1024, 16, 1})
    ->Args({256, 64, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The empirical NTK of one head on n pairs (Jacobian-free), in double as `ntk_sac ntk` does.
void BM_Ntk(benchmark::State& state) {
  nn::set_num_threads(int(state.range(2)));
  auto c = pretrain::make_critic<double>(spec(int(state.range(0))), 1);
  const auto x = inputs<double>(int(state.range(1)));
  for (auto _ : state) benchmark::DoNotOptimize(pretrain::ntk(c.q[0], x));
}
BENCHMARK(BM_Ntk)
    ->Args({1024, 256, 1})
    ->Args({1024, 256, 2})
    ->Args({256, 256, 1})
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
