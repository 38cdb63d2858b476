// gemm against a naive product for every transpose combination, on one thread and on two (where
// large products are split into per-thread blocks of C, with block edges that are not multiples
// of the SIMD width), and inside a parallel region (where it must stay on the calling thread).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <type_traits>
#include <vector>

#include "ntk_sac/nn/blas.h"

namespace ntk_sac::nn {
namespace {

template <typename T>
void expect_gemm_matches(bool ta, bool tb, int m, int n, int k) {
  const int lda = (ta ? m : k) + 3, ldb = (tb ? k : n) + 5, ldc = n + 7;  // strided views
  std::vector<T> a(std::size_t(ta ? k : m) * lda), b(std::size_t(tb ? n : k) * ldb);
  std::vector<T> c(std::size_t(m) * ldc);
  for (std::size_t i = 0; i < a.size(); ++i) a[i] = T(std::sin(0.37 * double(i)));
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = T(std::cos(0.11 * double(i)));
  for (std::size_t i = 0; i < c.size(); ++i) c[i] = T(std::sin(0.05 * double(i)));
  const std::vector<T> c0 = c;
  const T alpha = T(0.75), beta = T(-0.5);
  gemm<T>(ta, tb, m, n, k, alpha, a.data(), lda, b.data(), ldb, beta, c.data(), ldc);
  double worst = 0;
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < n; ++j) {
      double ref = 0;
      for (int l = 0; l < k; ++l) {
        const double x = ta ? a[std::size_t(l) * lda + i] : a[std::size_t(i) * lda + l];
        const double y = tb ? b[std::size_t(j) * ldb + l] : b[std::size_t(l) * ldb + j];
        ref += x * y;
      }
      ref = double(alpha) * ref + double(beta) * double(c0[std::size_t(i) * ldc + j]);
      worst = std::max(worst, std::abs(ref - double(c[std::size_t(i) * ldc + j])));
    }
  const double tolerance = std::is_same_v<T, float> ? 2e-3 : 1e-10;
  EXPECT_LT(worst, tolerance) << "ta " << ta << " tb " << tb << " m " << m << " n " << n << " k "
                              << k;
  // Padding between rows of C is never written.
  for (int i = 0; i < m; ++i)
    for (int j = n; j < ldc; ++j)
      ASSERT_EQ(c[std::size_t(i) * ldc + j], c0[std::size_t(i) * ldc + j]);
}

template <typename T>
void all_transposes(int m, int n, int k) {
  for (bool ta : {false, true})
    for (bool tb : {false, true}) expect_gemm_matches<T>(ta, tb, m, n, k);
}

class Gemm : public ::testing::TestWithParam<int> {
 protected:
  void SetUp() override { set_num_threads(GetParam()); }
  void TearDown() override { set_num_threads(1); }
};

TEST_P(Gemm, SmallProducts) {
  all_transposes<float>(37, 29, 53);
  all_transposes<double>(37, 29, 53);
}

// k = 1 (a one-output layer's input gradient) takes the outer-product path, also with beta = 0
// over a C holding NaN, which must not leak into the result.
TEST_P(Gemm, OuterProducts) {
  all_transposes<float>(37, 29, 1);
  all_transposes<double>(64, 256, 1);
  std::vector<float> a{1, 2}, b{3, 4, 5}, c(6, std::nanf(""));
  gemm<float>(false, false, 2, 3, 1, 2.f, a.data(), 1, b.data(), 3, 0.f, c.data(), 3);
  EXPECT_EQ(c, (std::vector<float>{6, 8, 10, 12, 16, 20}));
}

// 301 x 283 x 257 is above the size at which two threads split the product; tall and wide
// shapes split by rows and by columns respectively.
TEST_P(Gemm, LargeProductsSplitByRowsOrColumns) {
  all_transposes<float>(301, 283, 257);
  all_transposes<float>(61, 1031, 300);
  all_transposes<double>(301, 283, 257);
}

TEST_P(Gemm, InsideAParallelRegion) {
  int failures = 0;
#pragma omp parallel sections num_threads(2) reduction(+ : failures)
  {
#pragma omp section
    {
      all_transposes<float>(301, 283, 257);
      failures += ::testing::Test::HasFailure();
    }
#pragma omp section
    {
      all_transposes<float>(290, 300, 260);
      failures += ::testing::Test::HasFailure();
    }
  }
  EXPECT_EQ(failures, 0);
}

INSTANTIATE_TEST_SUITE_P(Threads, Gemm, ::testing::Values(1, 2));

}  // namespace
}  // namespace ntk_sac::nn
