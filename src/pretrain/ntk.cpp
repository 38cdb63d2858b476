#include "ntk_sac/pretrain/ntk.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>

#include "ntk_sac/nn/fourier.h"
#include "ntk_sac/nn/layer.h"
#include "ntk_sac/support/atomic_file.h"

namespace ntk_sac::pretrain {
namespace {

template <typename T>
void require_scalar(const nn::Network<T>& net, const nn::Matrix<T>& x) {
  if (net.out_features() != 1)
    throw std::invalid_argument("NTK: the network has " + std::to_string(net.out_features()) +
                                " outputs, a critic head has 1");
  if (x.cols() != net.in_features())
    throw std::invalid_argument("NTK: inputs have " + std::to_string(x.cols()) +
                                " features, the network takes " +
                                std::to_string(net.in_features()));
}

// True when every layer is one whose per-sample gradient the closed forms below cover.
template <typename T>
bool closed_form_applies(const nn::Network<T>& net) {
  for (int i = 0; i < net.num_layers(); ++i) {
    const auto t = net.layer(i).type();
    if (t != "linear" && t != "relu" && t != "tanh" && t != "layer_norm" && t != "lff" &&
        t != "rff")
      return false;
  }
  return true;
}

}  // namespace

template <typename T>
nn::MatrixD ntk(nn::Network<T>& net, const nn::Matrix<T>& x) {
  require_scalar(net, x);
  if (!closed_form_applies(net)) return ntk_naive(net, x);
  const auto n = x.rows();
  net.forward(x);
  // Output gradient 1 per sample, not summed: activation_gradient(i) holds each sample's own
  // dQ/d(input of layer i). Parameter gradients are not needed (and not touched).
  net.backward(nn::Matrix<T>::Ones(n, 1), /*param_grads=*/false, /*input_grad=*/false);
  nn::MatrixD k = nn::MatrixD::Zero(n, n);
  for (int i = 0; i < net.num_layers(); ++i) {
    const auto type = net.layer(i).type();
    if (type == "linear") {
      const nn::MatrixD h = net.activation(i).template cast<double>();
      const nn::MatrixD delta = net.activation_gradient(i + 1).template cast<double>();
      nn::MatrixD hh = h * h.transpose();
      hh.array() += 1.0;  // the bias: its per-sample gradient is Delta itself
      k.array() += (delta * delta.transpose()).array() * hh.array();
    } else if (type == "lff" || type == "rff") {
      // As a Linear layer on dQ/dz = dQ/dy o pi cos(pi z); RFF's frozen W adds no x x^T term.
      const auto& ff = static_cast<const nn::FourierFeatures<T>&>(net.layer(i));
      const nn::MatrixD h = net.activation(i).template cast<double>();
      const nn::MatrixD delta =
          net.activation_gradient(i + 1).cwiseProduct(ff.slope()).template cast<double>();
      nn::MatrixD hh = nn::MatrixD::Ones(n, n);
      if (!ff.frozen()) hh += h * h.transpose();
      k.array() += (delta * delta.transpose()).array() * hh.array();
    } else if (type == "layer_norm") {
      const auto& ln = static_cast<const nn::LayerNorm<T>&>(net.layer(i));
      const nn::MatrixD d = net.activation_gradient(i + 1).template cast<double>();
      const nn::MatrixD dx = d.cwiseProduct(ln.normalized().template cast<double>());
      k += dx * dx.transpose() + d * d.transpose();
    }
  }
  return k;
}

template <typename T>
nn::Matrix<T> per_sample_gradients(nn::Network<T>& net, const nn::Matrix<T>& x) {
  require_scalar(net, x);
  nn::Matrix<T> j(x.rows(), Eigen::Index(net.num_parameters()));
  const nn::Matrix<T> one = nn::Matrix<T>::Ones(1, 1);
  const nn::Vector<T> saved = net.gradients();
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    net.zero_grad();
    net.forward(x.row(i));
    net.backward(one, true, false);
    j.row(i) = net.gradients().transpose();
  }
  net.gradients() = saved;
  return j;
}

template <typename T>
nn::MatrixD ntk_naive(nn::Network<T>& net, const nn::Matrix<T>& x) {
  const nn::MatrixD j = per_sample_gradients(net, x).template cast<double>();
  return j * j.transpose();
}

template <typename T>
nn::Vector<T> directional_derivative(nn::Network<T>& net, const nn::Matrix<T>& x,
                                     const nn::Vector<T>& u) {
  require_scalar(net, x);
  if (u.size() != Eigen::Index(net.num_parameters()))
    throw std::invalid_argument("directional_derivative: direction has " +
                                std::to_string(u.size()) + " elements, the network " +
                                std::to_string(net.num_parameters()));
  bool forward_mode = true;
  for (int i = 0; i < net.num_layers(); ++i) {
    const auto t = net.layer(i).type();
    forward_mode =
        forward_mode && (t == "linear" || t == "relu" || t == "tanh" || t == "lff" || t == "rff");
  }
  if (!forward_mode) return per_sample_gradients(net, x) * u;
  // Tangent propagation: z = h W^T + b gives dz = dh W^T + h U_W^T + u_b.
  net.forward(x);
  nn::Matrix<T> tangent = nn::Matrix<T>::Zero(x.rows(), x.cols());
  std::size_t offset = 0;
  for (int i = 0; i < net.num_layers(); ++i) {
    const auto& layer = net.layer(i);
    const auto type = layer.type();
    if (type == "linear") {
      const auto& lin = static_cast<const nn::Linear<T>&>(layer);
      const int in = lin.in_features(), out = lin.out_features();
      nn::ConstMatrixMap<T> w(lin.weight(), out, in);
      nn::ConstMatrixMap<T> uw(u.data() + offset, out, in);
      nn::ConstVectorMap<T> ub(u.data() + offset + std::size_t(out) * in, out);
      nn::Matrix<T> next = tangent * w.transpose() + net.activation(i) * uw.transpose();
      next.rowwise() += ub.transpose();
      tangent = std::move(next);
    } else if (type == "lff" || type == "rff") {
      // dy = pi cos(pi z) o (dx W^T + x U_W^T + u_c), without U_W when W is frozen.
      const auto& ff = static_cast<const nn::FourierFeatures<T>&>(layer);
      const int in = ff.in_features(), out = ff.out_features();
      nn::ConstMatrixMap<T> w(ff.weight(), out, in);
      nn::ConstMatrixMap<T> uw(u.data() + offset, out, in);
      nn::ConstVectorMap<T> ub(u.data() + offset + std::size_t(out) * in, out);
      nn::Matrix<T> next = tangent * w.transpose();
      if (!ff.frozen()) next += net.activation(i) * uw.transpose();
      next.rowwise() += ub.transpose();
      tangent = next.cwiseProduct(ff.slope());
    } else if (type == "relu") {
      tangent = (net.activation(i + 1).array() > T(0)).select(tangent, T(0));
    } else {  // tanh
      tangent = tangent.array() * (T(1) - net.activation(i + 1).array().square());
    }
    offset += layer.num_parameters();
  }
  return tangent.col(0);
}

template nn::MatrixD ntk<float>(nn::Network<float>&, const nn::Matrix<float>&);
template nn::MatrixD ntk<double>(nn::Network<double>&, const nn::Matrix<double>&);
template nn::MatrixD ntk_naive<float>(nn::Network<float>&, const nn::Matrix<float>&);
template nn::MatrixD ntk_naive<double>(nn::Network<double>&, const nn::Matrix<double>&);
template nn::Matrix<float> per_sample_gradients<float>(nn::Network<float>&,
                                                       const nn::Matrix<float>&);
template nn::Matrix<double> per_sample_gradients<double>(nn::Network<double>&,
                                                         const nn::Matrix<double>&);
template nn::Vector<float> directional_derivative<float>(nn::Network<float>&,
                                                         const nn::Matrix<float>&,
                                                         const nn::Vector<float>&);
template nn::Vector<double> directional_derivative<double>(nn::Network<double>&,
                                                           const nn::Matrix<double>&,
                                                           const nn::Vector<double>&);

NtkMetrics ntk_metrics(const nn::MatrixD& k, double gamma, double delta) {
  if (k.rows() != k.cols()) throw std::invalid_argument("ntk_metrics: kernel is not square");
  NtkMetrics m;
  m.n = int(k.rows());
  m.gamma = gamma;
  m.delta = delta;
  if (m.n == 0) return m;
  const double n = m.n;
  m.mean_diagonal = k.diagonal().mean();
  const nn::VectorD off_row_sums = k.cwiseAbs().rowwise().sum() - k.diagonal().cwiseAbs();
  m.mean_abs_off_diagonal = m.n > 1 ? off_row_sums.sum() / (n * (n - 1)) : 0.0;
  m.ratio = m.mean_diagonal != 0 ? m.mean_abs_off_diagonal / m.mean_diagonal : 0.0;
  int holds = 0;
  for (int i = 0; i < m.n; ++i) holds += (1 + gamma) * off_row_sums[i] <= (1 - gamma) * k(i, i);
  m.condition7_fraction = holds / n;
  // Singular values of a symmetric matrix are its absolute eigenvalues.
  Eigen::SelfAdjointEigenSolver<nn::MatrixD> eig(k, Eigen::EigenvaluesOnly);
  std::vector<double> s(std::size_t(m.n));
  for (int i = 0; i < m.n; ++i) s[std::size_t(i)] = std::abs(eig.eigenvalues()[i]);
  std::sort(s.rbegin(), s.rend());
  double total = 0;
  for (double v : s) total += v;
  double cumulative = 0;
  for (int i = 0; i < m.n && total > 0; ++i) {
    cumulative += s[std::size_t(i)];
    if (cumulative >= (1 - delta) * total) {
      m.effective_rank = i + 1;
      break;
    }
  }
  return m;
}

void write_kernel_csv(const std::string& path, const nn::MatrixD& k) {
  std::string text;
  char cell[32];
  for (Eigen::Index i = 0; i < k.rows(); ++i)
    for (Eigen::Index j = 0; j < k.cols(); ++j) {
      std::snprintf(cell, sizeof cell, "%.9g%c", k(i, j), j + 1 == k.cols() ? '\n' : ',');
      text += cell;
    }
  support::write_file_atomically(path, text);
}

void viridis(double t, unsigned char rgb[3]) {
  // Polynomial fit (degree 6) of matplotlib's viridis; max error ~1/255 over [0, 1].
  static const double c[7][3] = {{0.2777273272234177, 0.005407344544966578, 0.3340998053353061},
                                 {0.1050930431085774, 1.404613529898575, 1.384590162594685},
                                 {-0.3308618287255563, 0.214847559468213, 0.09509516302823659},
                                 {-4.634230498983486, -5.799100973351585, -19.33244095627987},
                                 {6.228269936347081, 14.17993336680509, 56.69055260068105},
                                 {4.776384997670288, -13.74514537774601, -65.35303263337234},
                                 {-5.435455855934631, 4.645852612178535, 26.3124352495832}};
  t = std::isfinite(t) ? std::clamp(t, 0.0, 1.0) : 0.0;
  for (int ch = 0; ch < 3; ++ch) {
    double v = c[6][ch];
    for (int p = 5; p >= 0; --p) v = c[p][ch] + t * v;
    rgb[ch] = static_cast<unsigned char>(std::lround(255 * std::clamp(v, 0.0, 1.0)));
  }
}

tasks::Image kernel_heatmap(const std::vector<nn::MatrixD>& kernels, int cell, bool colour_bar) {
  if (kernels.empty()) throw std::invalid_argument("kernel_heatmap: no kernels");
  const int n = int(kernels.front().rows());
  for (const auto& k : kernels)
    if (k.rows() != n || k.cols() != n)
      throw std::invalid_argument("kernel_heatmap: kernels differ in size");
  if (cell <= 0) cell = std::max(1, 512 / std::max(n, 1));
  const int side = n * cell, gap = 12, bar = colour_bar ? 18 : 0;
  const int panels = int(kernels.size());
  tasks::Image img;
  img.width = gap + panels * (side + gap) + (colour_bar ? bar + gap : 0);
  img.height = side + 2 * gap;
  img.rgb.assign(std::size_t(img.width) * img.height * 3, 255);
  auto put = [&](int x, int y, const unsigned char* c) {
    auto* p = &img.rgb[(std::size_t(y) * img.width + x) * 3];
    p[0] = c[0];
    p[1] = c[1];
    p[2] = c[2];
  };
  for (int p = 0; p < panels; ++p) {
    const auto& k = kernels[std::size_t(p)];
    const double lo = k.minCoeff(), hi = k.maxCoeff();
    const double span = hi > lo ? hi - lo : 1.0;
    const int x0 = gap + p * (side + gap);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        unsigned char c[3];
        viridis((k(i, j) - lo) / span, c);
        for (int dy = 0; dy < cell; ++dy)
          for (int dx = 0; dx < cell; ++dx) put(x0 + j * cell + dx, gap + i * cell + dy, c);
      }
  }
  if (colour_bar) {
    const int x0 = gap + panels * (side + gap);
    for (int y = 0; y < side; ++y) {
      unsigned char c[3];
      viridis(1.0 - double(y) / std::max(side - 1, 1), c);  // top = each panel's max
      for (int dx = 0; dx < bar; ++dx) put(x0 + dx, gap + y, c);
    }
  }
  return img;
}

}  // namespace ntk_sac::pretrain
