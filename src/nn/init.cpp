#include "ntk_sac/nn/init.h"

#include <Eigen/QR>

namespace ntk_sac::nn {

template <typename T>
void orthogonal_(MatrixMap<T> w, std::mt19937_64& rng) {
  const Eigen::Index rows = w.rows(), cols = w.cols();
  const bool transposed = rows < cols;
  // QR of a tall normal matrix (computed in double for accuracy).
  Eigen::MatrixXd a(transposed ? cols : rows, transposed ? rows : cols);
  normal_(a.data(), std::size_t(a.size()), rng);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
  Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(a.rows(), a.cols());
  const Eigen::VectorXd d = qr.matrixQR().diagonal();
  for (Eigen::Index j = 0; j < q.cols(); ++j)
    if (d[j] < 0) q.col(j) = -q.col(j);
  if (transposed)
    w = q.transpose().cast<T>();
  else
    w = q.cast<T>();
}

template void orthogonal_<float>(MatrixMap<float>, std::mt19937_64&);
template void orthogonal_<double>(MatrixMap<double>, std::mt19937_64&);

}  // namespace ntk_sac::nn
