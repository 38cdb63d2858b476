#include "ntk_sac/nn/blas.h"

#include <dlfcn.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <type_traits>
#include <vector>

#include "ntk_sac/nn/tensor.h"

namespace ntk_sac::nn {
namespace {

enum { kRowMajor = 101, kNoTrans = 111, kTrans = 112 };
using Sgemm = void (*)(int, int, int, int, int, int, float, const float*, int, const float*, int,
                       float, float*, int);
using Dgemm = void (*)(int, int, int, int, int, int, double, const double*, int, const double*, int,
                       double, double*, int);

struct OpenBlas {
  void* handle = nullptr;
  Sgemm sgemm = nullptr;
  Dgemm dgemm = nullptr;
  void (*set_threads)(int) = nullptr;
  char* (*corename)() = nullptr;
  char* (*config)() = nullptr;
};

int g_threads = 1;

// A product against a naive one: OpenBLAS's kernel choice is trusted only if it computes right.
bool verify(const OpenBlas& blas) {
  const int m = 37, n = 29, k = 53;
  std::vector<float> a(m * k), b(k * n), c(m * n, 0.f);
  for (int i = 0; i < m * k; ++i) a[i] = std::sin(0.37f * i);
  for (int i = 0; i < k * n; ++i) b[i] = std::cos(0.11f * i);
  blas.sgemm(kRowMajor, kNoTrans, kNoTrans, m, n, k, 1.f, a.data(), k, b.data(), n, 0.f, c.data(),
             n);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < n; ++j) {
      double ref = 0;
      for (int l = 0; l < k; ++l) ref += double(a[i * k + l]) * b[l * n + j];
      if (std::abs(ref - c[i * n + j]) > 1e-3) return false;
    }
  return true;
}

OpenBlas load_openblas() {
  OpenBlas blas;
  if (const char* off = std::getenv("NTK_SAC_BLAS"); off && std::string(off) == "eigen")
    return blas;
  // The machine-wide OPENBLAS_CORETYPE (set for old numpy builds) would force slower kernels on
  // this library too; NTK_SAC_OPENBLAS_CORETYPE chooses one explicitly, and verify() guards the
  // automatic choice.
  if (const char* core = std::getenv("NTK_SAC_OPENBLAS_CORETYPE")) {
    setenv("OPENBLAS_CORETYPE", core, 1);
  } else {
    unsetenv("OPENBLAS_CORETYPE");
    unsetenv("OPENBLAS_L2_SIZE");
  }
  for (const char* path :
       {"/usr/lib/x86_64-linux-gnu/openblas-openmp/libopenblas.so.0",
        "/usr/lib/aarch64-linux-gnu/openblas-openmp/libopenblas.so.0", "libopenblas.so.0"}) {
    blas.handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (blas.handle) break;
  }
  if (!blas.handle) return blas;
  blas.sgemm = reinterpret_cast<Sgemm>(dlsym(blas.handle, "cblas_sgemm"));
  blas.dgemm = reinterpret_cast<Dgemm>(dlsym(blas.handle, "cblas_dgemm"));
  blas.set_threads =
      reinterpret_cast<void (*)(int)>(dlsym(blas.handle, "openblas_set_num_threads"));
  blas.corename = reinterpret_cast<char* (*)()>(dlsym(blas.handle, "openblas_get_corename"));
  blas.config = reinterpret_cast<char* (*)()>(dlsym(blas.handle, "openblas_get_config"));
  if (!blas.sgemm || !blas.dgemm || !blas.set_threads) {
    blas = OpenBlas{};
    return blas;
  }
  // All threading is ours (split_gemm): OpenBLAS's own threaded path allocates a buffer per call
  // and synchronises inside panels; ours splits C once and calls single-threaded kernels.
  blas.set_threads(1);
  if (!verify(blas)) {
    std::fprintf(stderr, "ntk_sac: OpenBLAS (%s) computed a wrong product; using Eigen\n",
                 blas.corename ? blas.corename() : "?");
    blas = OpenBlas{};
  }
  return blas;
}

const OpenBlas& openblas() {
  static const OpenBlas blas = load_openblas();
  return blas;
}

template <typename T>
void eigen_gemm(bool trans_a, bool trans_b, int m, int n, int k, T alpha, const T* a, int lda,
                const T* b, int ldb, T beta, T* c, int ldc) {
  using Stride = Eigen::OuterStride<>;
  using RowMap = Eigen::Map<const Matrix<T>, 0, Stride>;
  using ColMap = Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>, 0, Stride>;
  Eigen::Map<Matrix<T>, 0, Stride> C(c, m, n, Stride(ldc));
  if (beta == T(0))
    C.setZero();
  else if (beta != T(1))
    C *= beta;
  // A transposed row-major matrix is the same memory read as column-major.
  auto run = [&](const auto& A) {
    if (trans_b)
      C.noalias() += alpha * A * ColMap(b, k, n, Stride(ldb));
    else
      C.noalias() += alpha * A * RowMap(b, k, n, Stride(ldb));
  };
  if (trans_a)
    run(ColMap(a, m, k, Stride(lda)));
  else
    run(RowMap(a, m, k, Stride(lda)));
}

template <typename T>
void serial_gemm(bool trans_a, bool trans_b, int m, int n, int k, T alpha, const T* a, int lda,
                 const T* b, int ldb, T beta, T* c, int ldc) {
  const auto& blas = openblas();
  const int ta = trans_a ? kTrans : kNoTrans, tb = trans_b ? kTrans : kNoTrans;
  if constexpr (std::is_same_v<T, float>) {
    if (blas.sgemm)
      return blas.sgemm(kRowMajor, ta, tb, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc);
  } else {
    if (blas.dgemm)
      return blas.dgemm(kRowMajor, ta, tb, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc);
  }
  eigen_gemm(trans_a, trans_b, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc);
}

// With several threads a large product is split into one block of C per thread (parallel_blocks
// over panels of 16 rows or columns, so every block is whole SIMD panels), each computed by a
// single-threaded BLAS call: measured ~10-15% faster than OpenBLAS's own threading on the
// network's square shapes, which synchronises its threads inside each panel. Inside a parallel
// region (e.g. the two critics on one core each) products stay on the calling thread. Products
// down to 2^21 multiply-adds are split too: the skinny output layers (1024 x 1024 x 12) would
// otherwise be serial work with the second thread idle.
template <typename T>
void dispatch_gemm(bool trans_a, bool trans_b, int m, int n, int k, T alpha, const T* a, int lda,
                   const T* b, int ldb, T beta, T* c, int ldc) {
  if (double(m) * n * k < (1 << 21)) {
    serial_gemm(trans_a, trans_b, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc);
    return;
  }
  constexpr int kPanel = 16;
  const bool by_rows = m >= n;
  const int extent = by_rows ? m : n;
  parallel_blocks((extent + kPanel - 1) / kPanel, 2 * g_threads,
                  [&](std::int64_t first, std::int64_t panels) {
                    const int begin = int(first) * kPanel;
                    const int count = std::min(extent, int(first + panels) * kPanel) - begin;
                    if (by_rows)
                      serial_gemm(trans_a, trans_b, count, n, k, alpha,
                                  trans_a ? a + begin : a + std::size_t(begin) * lda, lda, b, ldb,
                                  beta, c + std::size_t(begin) * ldc, ldc);
                    else
                      serial_gemm(trans_a, trans_b, m, count, k, alpha, a, lda,
                                  trans_b ? b + std::size_t(begin) * ldb : b + begin, ldb, beta,
                                  c + begin, ldc);
                  });
}

}  // namespace

template <>
void gemm<float>(bool trans_a, bool trans_b, int m, int n, int k, float alpha, const float* a,
                 int lda, const float* b, int ldb, float beta, float* c, int ldc) {
  dispatch_gemm(trans_a, trans_b, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc);
}

template <>
void gemm<double>(bool trans_a, bool trans_b, int m, int n, int k, double alpha, const double* a,
                  int lda, const double* b, int ldb, double beta, double* c, int ldc) {
  dispatch_gemm(trans_a, trans_b, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc);
}

void set_num_threads(int threads) {
  g_threads = threads < 1 ? 1 : threads;
  Eigen::setNbThreads(g_threads);
  openblas();  // loaded (single-threaded) before the first product
}

int num_threads() { return g_threads; }

std::string blas_backend() {
  const auto& blas = openblas();
  if (!blas.sgemm) return "eigen";
  std::string name = blas.config ? blas.config() : "openblas";
  if (blas.corename) name += std::string(" (") + blas.corename() + ")";
  return name;
}

}  // namespace ntk_sac::nn
