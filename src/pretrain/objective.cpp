#include "ntk_sac/pretrain/objective.h"

#include <cmath>
#include <stdexcept>

#include "ntk_sac/nn/layer.h"
#include "ntk_sac/pretrain/ntk.h"

namespace ntk_sac::pretrain {
namespace {

double sign(double v) { return v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0); }

template <typename T>
Eigen::Index half_batch(const nn::Network<T>& net, const nn::Matrix<T>& x2) {
  if (x2.rows() == 0 || x2.rows() % 2)
    throw std::invalid_argument("objective: the batch [x; x'] needs an even, positive row count");
  if (x2.cols() != net.in_features() || net.out_features() != 1)
    throw std::invalid_argument("objective: batch has " + std::to_string(x2.cols()) +
                                " features, the critic head takes " +
                                std::to_string(net.in_features()));
  return x2.rows() / 2;
}

}  // namespace

template <typename T>
double SurrogateObjective<T>::evaluate(nn::Network<T>& net, const nn::Matrix<T>& x2,
                                       const nn::Vector<T>& u, const ObjectiveCoefficients& c,
                                       nn::Vector<T>& grad) {
  const Eigen::Index b = half_batch(net, x2);
  if (u.size() != Eigen::Index(net.num_parameters()))
    throw std::invalid_argument("surrogate: U has the wrong size");
  twin_.parameters() = net.parameters() + T(c.mu) * u;
  const auto& q0 = net.forward(x2);
  const auto& q1 = twin_.forward(x2);
  d_ = (q1.col(0).template cast<double>() - q0.col(0).template cast<double>()) / c.mu;
  const double s = u.template cast<double>().squaredNorm();
  const double scale = s / (double(b) * c.mu);
  weights_.resize(2 * b, 1);
  double j = 0;
  for (Eigen::Index i = 0; i < b; ++i) {  // O(B) scalars, not passes
    const double di = d_[i], dn = d_[b + i], sg = sign(di * dn);
    j += c.a * s * di * di - c.b * s * std::abs(di * dn);
    weights_(i, 0) = T(scale * (2 * c.a * di - c.b * sg * dn));
    weights_(b + i, 0) = T(scale * (-c.b * sg * di));
  }
  net.zero_grad();
  twin_.zero_grad();
  net.backward(weights_, true, false);
  twin_.backward(weights_, true, false);
  grad = twin_.gradients() - net.gradients();
  return j / double(b);
}

template class SurrogateObjective<float>;
template class SurrogateObjective<double>;

double ExactObjective::value(nn::Network<double>& net, const nn::MatrixD& x2,
                             const ObjectiveCoefficients& c) {
  const Eigen::Index b = half_batch(net, x2);
  nn::VectorD self = nn::VectorD::Zero(b), cross = nn::VectorD::Zero(b);
  bool closed_form = true;
  for (int i = 0; i < net.num_layers(); ++i) {
    const auto t = net.layer(i).type();
    closed_form = closed_form && (t == "linear" || t == "relu" || t == "tanh" || t == "layer_norm");
  }
  if (closed_form) {
    // Only the entries K_ii and K_ii' of the NTK, row by row, per layer (see ntk()).
    net.forward(x2);
    net.backward(nn::MatrixD::Ones(2 * b, 1), false, false);
    for (int i = 0; i < net.num_layers(); ++i) {
      const auto t = net.layer(i).type();
      if (t == "linear") {
        const auto& h = net.activation(i);
        const auto& d = net.activation_gradient(i + 1);
        const auto h0 = h.topRows(b), h1 = h.bottomRows(b);
        const auto d0 = d.topRows(b), d1 = d.bottomRows(b);
        self.array() +=
            d0.rowwise().squaredNorm().array() * (h0.rowwise().squaredNorm().array() + 1.0);
        cross.array() += d0.cwiseProduct(d1).rowwise().sum().array() *
                         (h0.cwiseProduct(h1).rowwise().sum().array() + 1.0);
      } else if (t == "layer_norm") {
        const auto& ln = static_cast<const nn::LayerNorm<double>&>(net.layer(i));
        const auto& d = net.activation_gradient(i + 1);
        const nn::MatrixD dx = d.cwiseProduct(ln.normalized());
        self += dx.topRows(b).rowwise().squaredNorm() + d.topRows(b).rowwise().squaredNorm();
        cross += dx.topRows(b).cwiseProduct(dx.bottomRows(b)).rowwise().sum() +
                 d.topRows(b).cwiseProduct(d.bottomRows(b)).rowwise().sum();
      }
    }
  } else {
    const nn::MatrixD g = per_sample_gradients(net, x2);
    self = g.topRows(b).rowwise().squaredNorm();
    cross = g.topRows(b).cwiseProduct(g.bottomRows(b)).rowwise().sum();
  }
  return (c.a * self.sum() - c.b * cross.cwiseAbs().sum()) / double(b);
}

double ExactObjective::evaluate(nn::Network<double>& net, const nn::MatrixD& x2,
                                const ObjectiveCoefficients& c, nn::VectorD& grad) {
  const Eigen::Index b = half_batch(net, x2);
  const auto p = Eigen::Index(net.num_parameters());
  const nn::MatrixD one = nn::MatrixD::Ones(1, 1);
  auto gradient_at = [&](nn::Network<double>& n, const nn::MatrixD& x) -> nn::VectorD {
    n.zero_grad();
    n.forward(x);
    n.backward(one, true, false);
    return n.gradients();
  };
  // H(x) v by central differences of gradients along v / |v|, step 1e-4 in parameter space
  // (truncation ~1e-8, rounding ~1e-12 relative, in double).
  auto hvp = [&](const nn::MatrixD& x, const nn::VectorD& v) -> nn::VectorD {
    const double norm = v.norm();
    if (norm == 0) return nn::VectorD::Zero(p);
    const double eps = 1e-4 / norm;
    twin_.parameters() = net.parameters() + eps * v;
    nn::VectorD up = gradient_at(twin_, x);
    twin_.parameters() = net.parameters() - eps * v;
    up -= gradient_at(twin_, x);
    return up / (2 * eps);
  };
  grad = nn::VectorD::Zero(p);
  double j = 0;
  for (Eigen::Index i = 0; i < b; ++i) {
    const nn::MatrixD xi = x2.row(i), xn = x2.row(b + i);
    const nn::VectorD g = gradient_at(net, xi), gn = gradient_at(net, xn);
    const double dot = g.dot(gn), sg = sign(dot);
    j += c.a * g.squaredNorm() - c.b * std::abs(dot);
    grad += hvp(xi, 2 * c.a * g - c.b * sg * gn);
    grad += hvp(xn, -c.b * sg * g);
  }
  net.zero_grad();
  grad /= double(b);
  return j / double(b);
}

}  // namespace ntk_sac::pretrain
