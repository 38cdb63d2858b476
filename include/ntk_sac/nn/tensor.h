// Dense types of the neural-network core. A batch is a row-major matrix: one sample per row.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace ntk_sac::nn {

template <typename T>
using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <typename T>
using Vector = Eigen::Matrix<T, Eigen::Dynamic, 1>;
template <typename T>
using VectorMap = Eigen::Map<Vector<T>>;
template <typename T>
using ConstVectorMap = Eigen::Map<const Vector<T>>;
template <typename T>
using MatrixMap = Eigen::Map<Matrix<T>>;
template <typename T>
using ConstMatrixMap = Eigen::Map<const Matrix<T>>;

/// The first rows of a matrix, read-only.
template <typename T>
using ConstRows = Eigen::Block<const Matrix<T>, Eigen::Dynamic, Eigen::Dynamic, true>;

/// Row numbers of a batch (a subset of its samples).
using RowIndices = std::vector<Eigen::Index>;
/// The same numbers as an index list for Eigen's indexed views, m(rows_of(r), Eigen::all): the
/// view keeps its index list by value, and a std::vector would be copied (allocated) each time.
inline Eigen::Map<const Eigen::Array<Eigen::Index, Eigen::Dynamic, 1>> rows_of(
    const RowIndices& rows) {
  return {rows.data(), Eigen::Index(rows.size())};
}

using MatrixF = Matrix<float>;
using VectorF = Vector<float>;
using MatrixD = Matrix<double>;
using VectorD = Vector<double>;

}  // namespace ntk_sac::nn
