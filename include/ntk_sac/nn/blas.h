// Matrix products of the core. Float and double GEMMs go to OpenBLAS when it is present
// (loaded at first use, kernels chosen for this CPU, checked against a reference product),
// otherwise to Eigen. Everything else in the core is Eigen.
#pragma once

#include <string>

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

/// Which backend serves gemm, e.g. "openblas 0.3.21 (SkylakeX)" or "eigen".
std::string blas_backend();

}  // namespace ntk_sac::nn
