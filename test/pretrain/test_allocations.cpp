// The pretraining step allocates nothing after its first call (as every hot loop of the project:
// nothing allocated after warm-up). Every malloc of the process is counted
// (ntk_sac_allocation_counter), Eigen's included.
#include <gtest/gtest.h>

#include <random>

#include "ntk_sac/nn/init.h"
#include "ntk_sac/nn/mlp.h"
#include "ntk_sac/pretrain/objective.h"
#include "ntk_sac/support/allocation_counter.h"

namespace ntk_sac::pretrain {
namespace {

// Allocations made by `steps` calls of f after a first (warm-up) call.
template <typename F>
long allocations_after_first(F&& f, int steps) {
  f();
  return long(support::allocations_during([&] {
    for (int i = 0; i < steps; ++i) f();
  }));
}

TEST(AllocationCounter, SeesEigenAllocations) {
  volatile double sink = 0;
  const long n = allocations_after_first(
      [&] {
        const nn::VectorD v = nn::VectorD::Constant(1000, 1.0);
        sink = sink + v.sum();
      },
      2);
  EXPECT_GE(n, 2);
}

template <typename T>
void expect_allocation_free_steps(nn::ActivationKind act) {
  auto net = nn::make_mlp<T>({6, {64, 48}, 1, act, false});
  std::mt19937_64 rng(4);
  net.initialize(nn::Init::kOrthogonal, rng);
  SurrogateObjective<T> obj(net);
  GaussianSource gauss(5);
  nn::Vector<T> u(Eigen::Index(net.num_parameters())), grad;
  // Not Matrix::Random: it draws from std::rand, which later tests of this binary depend on.
  nn::Matrix<T> x2(2 * 32, 6);
  std::uniform_real_distribution<double> unit(-1, 1);
  for (Eigen::Index i = 0; i < x2.size(); ++i) x2.data()[i] = T(unit(rng));
  const ObjectiveCoefficients c{1, 1, 1e-4};
  double j = 0;
  const long n = allocations_after_first(
      [&] {
        gauss.fill(u);
        j += obj.evaluate(net, x2, u, c, grad);
        net.parameters() += T(1e-6) * grad;
      },
      3);
  EXPECT_EQ(n, 0);
  EXPECT_TRUE(std::isfinite(j));
}

TEST(SurrogateAllocations, NoneAfterTheFirstStepFloatReLU) {
  expect_allocation_free_steps<float>(nn::ActivationKind::kReLU);
}
TEST(SurrogateAllocations, NoneAfterTheFirstStepDoubleTanh) {
  expect_allocation_free_steps<double>(nn::ActivationKind::kTanh);
}

}  // namespace
}  // namespace ntk_sac::pretrain
