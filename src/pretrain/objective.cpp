#include "ntk_sac/pretrain/objective.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "ntk_sac/nn/blas.h"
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
  net.backward(weights_, true, false, /*accumulate=*/false);
  twin_.backward(weights_, true, false, /*accumulate=*/false);
  grad = twin_.gradients() - net.gradients();
  return j / double(b);
}

template class SurrogateObjective<float>;
template class SurrogateObjective<double>;

namespace {

bool closed_form_layer(const std::string& t) {
  return t == "linear" || t == "relu" || t == "tanh" || t == "layer_norm";
}

// K_ii (self) and K_ii' (cross) of every pair, per layer, from the activations and the deltas of
// a forward pass and a backward pass with output gradient 1 per row (see ntk()).
void pair_entries(const nn::Network<double>& net, Eigen::Index b, nn::VectorD& self,
                  nn::VectorD& cross) {
  self.setZero(b);
  cross.setZero(b);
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
      const auto dx = d.cwiseProduct(ln.normalized());
      self += dx.topRows(b).rowwise().squaredNorm() + d.topRows(b).rowwise().squaredNorm();
      cross += dx.topRows(b).cwiseProduct(dx.bottomRows(b)).rowwise().sum() +
               d.topRows(b).cwiseProduct(d.bottomRows(b)).rowwise().sum();
    }
  }
}

// The per-row parameter directions are combinations of the pair's two per-sample gradients:
// v_r = alpha_r g_p + beta_r g'_p, p = r mod B (g_p from row p, g'_p from row B + p). Their
// pieces are rows of first-pass matrices M (2B rows) taken from the pair's two rows:
//   out.row(r) += top[r] M.row(p) + bottom[r] M.row(B + p)   (two block operations).
template <typename M>
void add_partners(nn::MatrixD& out, const nn::VectorD& top, const nn::VectorD& bottom, const M& m) {
  const Eigen::Index b = out.rows() / 2;
  for (const Eigen::Index half : {Eigen::Index(0), b})
    out.middleRows(half, b).array() +=
        m.topRows(b).array().colwise() * top.segment(half, b).array() +
        m.bottomRows(b).array().colwise() * bottom.segment(half, b).array();
}

// out[r] = coef[r] * (a.row(r) . n.row(p) + shift), n.row(p) the pair's first (from_top) or second
// row: the dot products of a row with its pair partners.
void partner_dots(nn::VectorD& out, const nn::VectorD& coef, const nn::MatrixD& a,
                  const nn::MatrixD& n, bool from_top, double shift) {
  const Eigen::Index b = a.rows() / 2;
  const auto partner = from_top ? n.topRows(b) : n.bottomRows(b);
  out.resize(a.rows());
  for (const Eigen::Index half : {Eigen::Index(0), b})
    out.segment(half, b) = a.middleRows(half, b).cwiseProduct(partner).rowwise().sum();
  out = (coef.array() * (out.array() + shift)).matrix();
}

}  // namespace

bool ExactObjective::batched(const nn::Network<double>& net) {
  for (int i = 0; i < net.num_layers(); ++i)
    if (!closed_form_layer(net.layer(i).type())) return false;
  return true;
}

double ExactObjective::value(nn::Network<double>& net, const nn::MatrixD& x2,
                             const ObjectiveCoefficients& c) {
  const Eigen::Index b = half_batch(net, x2);
  nn::VectorD self, cross;
  if (batched(net)) {
    net.forward(x2);
    net.backward(nn::MatrixD::Ones(2 * b, 1), false, false);
    pair_entries(net, b, self, cross);
  } else {
    const nn::MatrixD g = per_sample_gradients(net, x2);
    self = g.topRows(b).rowwise().squaredNorm();
    cross = g.topRows(b).cwiseProduct(g.bottomRows(b)).rowwise().sum();
  }
  return (c.a * self.sum() - c.b * cross.cwiseAbs().sum()) / double(b);
}

// grad J = sum_r H_r v_r (1/B folded into alpha, beta) by Pearlmutter's R-operator: the
// directional derivative, along a parameter tangent that differs per row, of the backward pass
// with output gradient 1 per row, summed over the rows. Notation per layer: h (input), y
// (output), d = dQ/dy (first pass), t = R{h} (forward tangent, zero below the first parameterised
// layer), e = R{d} (backward tangent, zero at the output), p' = B + p. Linear layer: the tangent
// of (W, b) at row r is V_r = alpha_r d_p h_p^T + beta_r d_p' h_p'^T, c_r = alpha_r d_p +
// beta_r d_p', so
//   R{y}_r     = W t_r + alpha_r d_p (h_p . h_r + 1) + beta_r d_p' (h_p' . h_r + 1),
//   R{dQ/dh}_r = W^T e_r + alpha_r h_p (d_p . d_r) + beta_r h_p' (d_p' . d_r),
//   R{grad W}  = sum_r e_r h_r^T + d_r t_r^T (two GEMMs),  R{grad b} = sum_r e_r.
// ReLU: R{y} = 1[y > 0] t, R{dQ/dh} = 1[y > 0] e.
// Tanh: R{y} = (1 - y^2) t, R{dQ/dh} = (1 - y^2) e - 2 y R{y} d.
// LayerNorm y = gamma xhat + beta, per-row tangents gamma'_r = alpha_r (d o xhat)_p +
// beta_r (d o xhat)_p' and beta'_r = alpha_r d_p + beta_r d_p'; with g = gamma d and
// dQ/dx = rstd (g - mean(g) - xhat mean(g xhat)):
//   R{xhat} = rstd (t - mean(t) - xhat mean(xhat t)),
//   R{y} = gamma' xhat + gamma R{xhat} + beta',  R{g} = gamma e + gamma' d,
//   R{dQ/dx} = -rstd mean(xhat t) dQ/dx + rstd (R{g} - mean(R{g}) - R{xhat} mean(g xhat)
//              - xhat mean(R{g} xhat + g R{xhat})),
//   R{grad gamma} = sum_r e xhat + d R{xhat},  R{grad beta} = sum_r e.
double ExactObjective::evaluate(nn::Network<double>& net, const nn::MatrixD& x2,
                                const ObjectiveCoefficients& c, nn::VectorD& grad) {
  const Eigen::Index b = half_batch(net, x2);
  if (!batched(net)) return evaluate_per_pair(net, x2, c, grad);
  const double j = first_pass(net, x2, c, b);
  forward_tangents(net);
  backward_tangents(net, grad);
  return j;
}

// h and d of every layer and row, the NTK entries, the signs and the coefficients; returns J.
double ExactObjective::first_pass(nn::Network<double>& net, const nn::MatrixD& x2,
                                  const ObjectiveCoefficients& c, Eigen::Index b) {
  const Eigen::Index rows = 2 * b;
  ones_.setOnes(rows, 1);
  net.forward(x2);
  net.backward(ones_, false, false);
  pair_entries(net, b, self_, cross_);
  const double j = (c.a * self_.sum() - c.b * cross_.cwiseAbs().sum()) / double(b);
  alpha_.resize(rows);
  beta_.resize(rows);
  alpha_.head(b).setConstant(2 * c.a / double(b));
  alpha_.tail(b) = cross_.unaryExpr(&sign) * (-c.b / double(b));
  beta_.head(b) = alpha_.tail(b);
  beta_.tail(b).setZero();
  return j;
}

// Forward tangents R{h} of every layer's output (tangent_), from the first pass.
void ExactObjective::forward_tangents(const nn::Network<double>& net) {
  const Eigen::Index rows = ones_.rows();
  const int layers = net.num_layers();
  const double* params = net.parameters().data();
  offsets_.assign(std::size_t(layers) + 1, 0);
  for (int l = 0; l < layers; ++l)
    offsets_[std::size_t(l) + 1] = offsets_[std::size_t(l)] + net.layer(l).num_parameters();
  tangent_.resize(std::size_t(layers) + 1);
  tangent_[0].setZero(rows, net.in_features());
  first_tangent_ = layers;  // tangent_[l] is exactly zero for l < first_tangent_
  for (int l = 0; l < layers; ++l) {
    const auto& layer = net.layer(l);
    const auto type = layer.type();
    const int in = layer.in_features(), out = layer.out_features();
    const double* theta = params + offsets_[std::size_t(l)];
    const auto& h = net.activation(l);
    const auto& y = net.activation(l + 1);
    const auto& d = net.activation_gradient(l + 1);
    const auto& t = tangent_[std::size_t(l)];
    auto& ty = tangent_[std::size_t(l) + 1];
    ty.resize(rows, out);
    if (type == "linear") {
      if (l < first_tangent_)
        ty.setZero();
      else
        nn::gemm<double>(false, true, int(rows), out, in, 1.0, t.data(), in, theta, in, 0.0,
                         ty.data(), out);
      partner_dots(coef_top_, alpha_, h, h, true, 1.0);
      partner_dots(coef_bottom_, beta_, h, h, false, 1.0);
      add_partners(ty, coef_top_, coef_bottom_, d);
      first_tangent_ = std::min(first_tangent_, l + 1);
    } else if (type == "relu") {
      ty = (y.array() > 0.0).select(t, 0.0);
    } else if (type == "tanh") {
      ty = t.array() * (1.0 - y.array().square());
    } else {  // layer_norm
      const auto& ln = static_cast<const nn::LayerNorm<double>&>(layer);
      const auto gamma = nn::ConstVectorMap<double>(theta, out);
      normalized_tangent(ln, t);  // xhat_dot_
      gamma_tangent(ln, d);       // gamma_dot_
      ty = (xhat_dot_.array().rowwise() * gamma.transpose().array()) +
           gamma_dot_.array() * ln.normalized().array();
      add_partners(ty, alpha_, beta_, d);  // beta'
      first_tangent_ = std::min(first_tangent_, l + 1);
    }
  }
}

// Backward tangents from the output down, and the summed Hessian-vector products as the
// parameter gradient.
void ExactObjective::backward_tangents(nn::Network<double>& net, nn::VectorD& grad) {
  const Eigen::Index rows = ones_.rows();
  const int layers = net.num_layers();
  const double* params = net.parameters().data();
  grad.setZero(Eigen::Index(net.num_parameters()));
  back_.setZero(rows, net.out_features());
  for (int l = layers - 1; l >= 0; --l) {
    const auto& layer = net.layer(l);
    const auto type = layer.type();
    const int in = layer.in_features(), out = layer.out_features();
    const double* theta = params + offsets_[std::size_t(l)];
    double* g = grad.data() + offsets_[std::size_t(l)];
    const auto& h = net.activation(l);
    const auto& y = net.activation(l + 1);
    const auto& d = net.activation_gradient(l + 1);
    const auto& t = tangent_[std::size_t(l)];
    const bool need_input = l > 0;
    back_next_.resize(rows, in);
    if (type == "linear") {
      nn::gemm<double>(true, false, out, in, int(rows), 1.0, back_.data(), out, h.data(), in, 1.0,
                       g, in);
      if (l >= first_tangent_)
        nn::gemm<double>(true, false, out, in, int(rows), 1.0, d.data(), out, t.data(), in, 1.0, g,
                         in);
      nn::VectorMap<double>(g + std::size_t(out) * in, out) += back_.colwise().sum().transpose();
      if (need_input) {
        nn::gemm<double>(false, false, int(rows), in, out, 1.0, back_.data(), out, theta, in, 0.0,
                         back_next_.data(), in);
        partner_dots(coef_top_, alpha_, d, d, true, 0.0);
        partner_dots(coef_bottom_, beta_, d, d, false, 0.0);
        add_partners(back_next_, coef_top_, coef_bottom_, h);
      }
    } else if (type == "relu") {
      back_next_ = (y.array() > 0.0).select(back_, 0.0);
    } else if (type == "tanh") {
      back_next_ = back_.array() * (1.0 - y.array().square()) -
                   2.0 * y.array() * tangent_[std::size_t(l) + 1].array() * d.array();
    } else {  // layer_norm
      layer_norm_backward_tangent(net, l, g, need_input);
    }
    back_.swap(back_next_);
  }
}

// Layer l, a LayerNorm: its parameters' part of the gradient into g and, if need_input, the
// backward tangent below it into back_next_.
void ExactObjective::layer_norm_backward_tangent(nn::Network<double>& net, int l, double* g,
                                                 bool need_input) {
  const auto& layer = net.layer(l);
  const int out = layer.out_features();
  const double* theta = net.parameters().data() + offsets_[std::size_t(l)];
  const auto& d = net.activation_gradient(l + 1);
  const auto& t = tangent_[std::size_t(l)];
  const auto& ln = static_cast<const nn::LayerNorm<double>&>(layer);
  const auto& xhat = ln.normalized();
  const auto& rstd = ln.inv_std();
  const auto gamma = nn::ConstVectorMap<double>(theta, out);
  normalized_tangent(ln, t);  // xhat_dot_
  nn::VectorMap<double>(g, out) +=
      (back_.cwiseProduct(xhat) + d.cwiseProduct(xhat_dot_)).colwise().sum().transpose();
  nn::VectorMap<double>(g + out, out) += back_.colwise().sum().transpose();
  if (need_input) {
    gamma_tangent(ln, d);  // gamma_dot_, then R{g} in its place
    gamma_dot_ =
        (back_.array().rowwise() * gamma.transpose().array()) + d.array() * gamma_dot_.array();
    const auto g0 = d.array().rowwise() * gamma.transpose().array();
    mean_[0] = g0.rowwise().mean();                   // mean(g)
    mean_[1] = (g0 * xhat.array()).rowwise().mean();  // mean(g xhat)
    mean_[2] = gamma_dot_.rowwise().mean();           // mean(R{g})
    mean_[3] = (gamma_dot_.array() * xhat.array() + g0 * xhat_dot_.array())
                   .rowwise()
                   .mean();                            // mean(R{g xhat})
    mean_[4] = t.cwiseProduct(xhat).rowwise().mean();  // mean(xhat t)
    back_next_ =
        net.activation_gradient(l).array().colwise() * (-rstd.array() * mean_[4].array()) +
        (gamma_dot_.array().colwise() - mean_[2].array() -
         xhat_dot_.array().colwise() * mean_[1].array() - xhat.array().colwise() * mean_[3].array())
                .colwise() *
            rstd.array();
  }
}

void ExactObjective::normalized_tangent(const nn::LayerNorm<double>& ln, const nn::MatrixD& t) {
  const auto& xhat = ln.normalized();
  mean_[0] = t.rowwise().mean();
  mean_[1] = t.cwiseProduct(xhat).rowwise().mean();
  xhat_dot_ = (t.array().colwise() - mean_[0].array() - xhat.array().colwise() * mean_[1].array())
                  .colwise() *
              ln.inv_std().array();
}

void ExactObjective::gamma_tangent(const nn::LayerNorm<double>& ln, const nn::MatrixD& d) {
  gamma_dot_.setZero(d.rows(), d.cols());
  add_partners(gamma_dot_, alpha_, beta_, d.cwiseProduct(ln.normalized()));
}

double ExactObjective::evaluate_per_pair(nn::Network<double>& net, const nn::MatrixD& x2,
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
