// The pixel critic of SAC+AE as a network of its own: one encoder (convolutions, fc, LayerNorm,
// tanh) shared by two ReLU MLP heads Q1, Q2 on concat(features, action), all in one parameter
// buffer (encoder first, the layout of sac::PixelSacAgent's critic), in either precision; and its
// exact empirical NTK. Below SAC (library ntk_sac_ntk), because the training loop monitors the
// pixel critic's NTK as the pretraining measures it; its files and J_SUR are in pixel_critic.h.
#pragma once

#include <array>
#include <map>
#include <string>
#include <vector>

#include "ntk_sac/nn/conv.h"
#include "ntk_sac/nn/network.h"

namespace ntk_sac::pretrain {

/// The architecture (sac::PixelSacConfig's critic part; its defaults).
struct PixelCriticSpec {
  int action_dim = 0;
  int image_size = 84;
  int frame_stack = 3;
  int filters = 32;
  std::vector<int> strides{2, 1, 1, 1};
  int feature_dim = 50;
  std::vector<int> hidden{1024, 1024};

  nn::ImageShape observation() const { return {3 * frame_stack, image_size, image_size}; }
  int observation_size() const { return observation().size(); }
  /// "9x84x84 -> 4 conv (32, strides 2,1,1,1) -> 50 | 1024,1024 relu"
  std::string describe() const;
};

template <typename T>
class PixelCritic {
 public:
  explicit PixelCritic(const PixelCriticSpec& spec);
  PixelCritic(const PixelCritic&) = delete;
  PixelCritic& operator=(const PixelCritic&) = delete;

  const PixelCriticSpec& spec() const { return spec_; }
  nn::Network<T>& encoder() { return encoder_; }
  const nn::Network<T>& encoder() const { return encoder_; }
  nn::Network<T>& head(int k) { return q_[std::size_t(k)]; }
  const nn::Network<T>& head(int k) const { return q_[std::size_t(k)]; }
  nn::VectorMap<T> parameters() { return group_.parameters(); }
  nn::ConstVectorMap<T> parameters() const { return group_.parameters(); }
  nn::VectorMap<T> gradients() { return group_.gradients(); }
  std::size_t num_parameters() const { return group_.size(); }
  std::size_t encoder_parameters() const { return encoder_.num_parameters(); }
  /// Where head k's parameters start in parameters() (Q_k depends on the encoder's and these).
  std::size_t head_offset(int k) const;

  /// Both heads on rows of frame stacks (n x observation_size, values in [0, 1]) and actions.
  void forward(const nn::Matrix<T>& obs, const nn::Matrix<T>& action);
  /// Q_k of the last forward (n x 1).
  const nn::Matrix<T>& q(int k) const { return q_[std::size_t(k)].output(); }
  /// d(sum_r w1_r Q1_r + w2_r Q2_r)/d(theta) of the last forward into gradients() (overwritten);
  /// a null weight leaves that head out (its gradient zero).
  void backward(const nn::Matrix<T>* w1, const nn::Matrix<T>* w2);

  std::map<std::string, std::string> metadata;  ///< extra metadata read or to write

 private:
  PixelCriticSpec spec_;
  nn::Network<T> encoder_;
  std::array<nn::Network<T>, 2> q_;
  nn::ParameterGroup<T> group_;
  nn::Matrix<T> sa_, grad_h_;
};

/// The exact empirical NTK of head k (0 or 1) over every parameter Q_k depends on: the MLP's and
/// the encoder's Linear and LayerNorm parts in closed form (ntk.h) from one batched backward
/// pass, the convolutions' from per-sample gradients of their weights (one pass per row, a
/// Gram matrix of n x conv-parameters). Returns K in double.
template <typename T>
nn::MatrixD pixel_ntk(PixelCritic<T>& critic, int k, const nn::Matrix<T>& obs,
                      const nn::Matrix<T>& action);
/// Reference: J J^T of the per-sample gradients of Q_k over all parameters (n x P).
template <typename T>
nn::MatrixD pixel_ntk_naive(PixelCritic<T>& critic, int k, const nn::Matrix<T>& obs,
                            const nn::Matrix<T>& action);

}  // namespace ntk_sac::pretrain
