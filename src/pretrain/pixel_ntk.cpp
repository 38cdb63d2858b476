#include "ntk_sac/pretrain/pixel_ntk.h"

#include <stdexcept>

#include "ntk_sac/nn/encoder.h"
#include "ntk_sac/nn/mlp.h"
#include "ntk_sac/pretrain/ntk.h"

namespace ntk_sac::pretrain {
namespace {

nn::PixelEncoderSpec encoder_spec(const PixelCriticSpec& s) {
  nn::PixelEncoderSpec e;
  e.input = s.observation();
  e.filters = s.filters;
  e.strides = s.strides;
  e.feature_dim = s.feature_dim;
  return e;
}

nn::MlpSpec head_spec(const PixelCriticSpec& s) {
  nn::MlpSpec m;
  m.input_dim = s.feature_dim + s.action_dim;
  m.hidden = s.hidden;
  m.output_dim = 1;
  m.activation = nn::ActivationKind::kReLU;  // SAC-AE's Q trunks
  return m;
}

}  // namespace

std::string PixelCriticSpec::describe() const {
  return std::to_string(3 * frame_stack) + "x" + std::to_string(image_size) + "x" +
         std::to_string(image_size) + " -> " + std::to_string(strides.size()) + " conv (" +
         std::to_string(filters) + ", strides " + nn::format_widths(strides) + ") -> " +
         std::to_string(feature_dim) + " | " + nn::format_widths(hidden) + " relu";
}

template <typename T>
PixelCritic<T>::PixelCritic(const PixelCriticSpec& spec)
    : spec_(spec),
      encoder_(nn::make_pixel_encoder<T>(encoder_spec(spec))),
      q_{nn::make_mlp<T>(head_spec(spec)), nn::make_mlp<T>(head_spec(spec))},
      group_({&encoder_, &q_[0], &q_[1]}) {
  if (spec.action_dim < 1) throw std::invalid_argument("pixel critic: action_dim must be >= 1");
}

template <typename T>
std::size_t PixelCritic<T>::head_offset(int k) const {
  return encoder_.num_parameters() + (k == 0 ? 0 : q_[0].num_parameters());
}

template <typename T>
void PixelCritic<T>::forward(const nn::Matrix<T>& obs, const nn::Matrix<T>& action) {
  if (obs.cols() != spec_.observation_size() || action.cols() != spec_.action_dim ||
      obs.rows() != action.rows())
    throw std::invalid_argument(
        "pixel critic: batch of " + std::to_string(obs.rows()) + " x " +
        std::to_string(obs.cols()) + " observations and " + std::to_string(action.rows()) + " x " +
        std::to_string(action.cols()) + " actions, the critic takes " +
        std::to_string(spec_.observation_size()) + " and " + std::to_string(spec_.action_dim));
  const int f = spec_.feature_dim;
  sa_.resize(obs.rows(), f + spec_.action_dim);
  sa_.leftCols(f) = encoder_.forward(obs);
  sa_.rightCols(spec_.action_dim) = action;
  for (auto& q : q_) q.forward(sa_);
}

template <typename T>
void PixelCritic<T>::backward(const nn::Matrix<T>* w1, const nn::Matrix<T>* w2) {
  const int f = spec_.feature_dim;
  grad_h_.setZero(sa_.rows(), f);
  const nn::Matrix<T>* w[2] = {w1, w2};
  for (std::size_t k = 0; k < 2; ++k) {
    if (!w[k]) {
      q_[k].zero_grad();
      continue;
    }
    q_[k].backward(*w[k], true, true, /*accumulate=*/false);
    grad_h_ += q_[k].input_gradient().leftCols(f);
  }
  encoder_.backward(grad_h_, true, false, /*accumulate=*/false);
}

template class PixelCritic<float>;
template class PixelCritic<double>;

template <typename T>
nn::MatrixD pixel_ntk(PixelCritic<T>& critic, int k, const nn::Matrix<T>& obs,
                      const nn::Matrix<T>& action) {
  if (k != 0 && k != 1) throw std::invalid_argument("pixel NTK: head must be 0 or 1");
  const Eigen::Index n = obs.rows();
  critic.forward(obs, action);
  const nn::Matrix<T> sa = critic.head(k).activation(0);
  // The head's parameters in closed form; then dQ_k/dh of each sample (not summed).
  nn::MatrixD kernel = ntk(critic.head(k), sa);
  auto& head = critic.head(k);
  head.forward(sa);
  head.backward(nn::Matrix<T>::Ones(n, 1), false, true);
  const nn::Matrix<T> dh = head.input_gradient().leftCols(critic.spec().feature_dim);
  auto& enc = critic.encoder();  // its activations are those of critic.forward(obs, ...)
  enc.backward(dh, false, false);
  std::size_t conv_params = 0;
  for (int i = 0; i < enc.num_layers(); ++i) {
    const auto type = enc.layer(i).type();
    if (type == "conv2d") {
      conv_params += enc.layer(i).num_parameters();
    } else if (type == "linear") {  // K += (Delta Delta^T) o (H H^T + 1), as ntk()
      const nn::MatrixD h = enc.activation(i).template cast<double>();
      const nn::MatrixD delta = enc.activation_gradient(i + 1).template cast<double>();
      nn::MatrixD hh = h * h.transpose();
      hh.array() += 1.0;
      kernel.array() += (delta * delta.transpose()).array() * hh.array();
    } else if (type == "layer_norm") {
      const auto& ln = static_cast<const nn::LayerNorm<T>&>(enc.layer(i));
      const nn::MatrixD d = enc.activation_gradient(i + 1).template cast<double>();
      const nn::MatrixD dx = d.cwiseProduct(ln.normalized().template cast<double>());
      kernel += dx * dx.transpose() + d * d.transpose();
    } else if (type != "relu" && type != "tanh") {
      throw std::invalid_argument("pixel NTK: the encoder has a " + type + " layer");
    }
  }
  // The convolutions come first in the encoder's buffer: their per-sample gradients, one row each.
  nn::MatrixD g(n, Eigen::Index(conv_params));
  for (Eigen::Index r = 0; r < n; ++r) {
    enc.forward(obs.row(r));
    enc.backward(dh.row(r), true, false, /*accumulate=*/false);
    g.row(r) = enc.gradients().head(Eigen::Index(conv_params)).template cast<double>().transpose();
  }
  kernel += g * g.transpose();
  critic.gradients().setZero();
  return kernel;
}

template <typename T>
nn::MatrixD pixel_ntk_naive(PixelCritic<T>& critic, int k, const nn::Matrix<T>& obs,
                            const nn::Matrix<T>& action) {
  const nn::Matrix<T> one = nn::Matrix<T>::Ones(1, 1);
  nn::MatrixD j(obs.rows(), Eigen::Index(critic.num_parameters()));
  for (Eigen::Index r = 0; r < obs.rows(); ++r) {
    critic.forward(obs.row(r), action.row(r));
    critic.backward(k == 0 ? &one : nullptr, k == 1 ? &one : nullptr);
    j.row(r) = critic.gradients().template cast<double>().transpose();
  }
  critic.gradients().setZero();
  return j * j.transpose();
}

template nn::MatrixD pixel_ntk<float>(PixelCritic<float>&, int, const nn::Matrix<float>&,
                                      const nn::Matrix<float>&);
template nn::MatrixD pixel_ntk<double>(PixelCritic<double>&, int, const nn::Matrix<double>&,
                                       const nn::Matrix<double>&);
template nn::MatrixD pixel_ntk_naive<float>(PixelCritic<float>&, int, const nn::Matrix<float>&,
                                            const nn::Matrix<float>&);
template nn::MatrixD pixel_ntk_naive<double>(PixelCritic<double>&, int, const nn::Matrix<double>&,
                                             const nn::Matrix<double>&);

}  // namespace ntk_sac::pretrain
