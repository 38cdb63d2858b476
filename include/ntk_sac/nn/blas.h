// Matrix products of the core. Float and double GEMMs go to OpenBLAS when it is present
// (loaded at first use, kernels chosen for this CPU, checked against a reference product),
// otherwise to Eigen. Everything else in the core is Eigen.
#pragma once

#include <omp.h>

#include <algorithm>
#include <cstdint>
#include <string>
#include <utility>

namespace ntk_sac::nn {

/// C = alpha * op(A) * op(B) + beta * C for row-major matrices; op(X) = X or X^T.
/// op(A) is m x k, op(B) is k x n, C is m x n; lda, ldb, ldc are row strides.
template <typename T>
void gemm(bool trans_a, bool trans_b, int m, int n, int k, T alpha, const T* a, int lda, const T* b,
          int ldb, T beta, T* c, int ldc);

/// Threads used by matrix products (1 = the caller's thread only). With more, a large product is
/// split into one block of C per thread (each a single-threaded BLAS call); inside an OpenMP
/// parallel region products stay on the calling thread.
void set_num_threads(int threads);
int num_threads();

/// Runs fn(begin, count) over [0, n) in one contiguous block per gemm thread when n >= min_parallel
/// (elementwise work over parameter-sized vectors or large batches, which would otherwise be the
/// serial part of a multi-threaded step), else once on the calling thread; never nested.
template <typename F>
void parallel_blocks(std::int64_t n, std::int64_t min_parallel, F&& fn) {
  const int threads = num_threads();
  if (threads < 2 || n < min_parallel || omp_in_parallel()) {
    fn(std::int64_t(0), n);
    return;
  }
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int t = 0; t < threads; ++t) {
    const std::int64_t begin = n * t / threads, end = n * (t + 1) / threads;
    fn(begin, end - begin);
  }
}

/// parallel_blocks over the rows of a batch of `cols` columns, from about 2^17 elements on:
/// elementwise work on large batches runs on the gemm threads too, small batches stay on one.
template <typename F>
void for_row_blocks(std::int64_t rows, std::int64_t cols, F&& fn) {
  const std::int64_t min_rows = (std::int64_t(1) << 17) / std::max<std::int64_t>(cols, 1);
  parallel_blocks(rows, std::max<std::int64_t>(2, min_rows), std::forward<F>(fn));
}

/// Which backend serves gemm, e.g. "openblas 0.3.21 (SkylakeX)" or "eigen".
std::string blas_backend();

}  // namespace ntk_sac::nn
