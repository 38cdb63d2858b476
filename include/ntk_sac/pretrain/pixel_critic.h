// The pixel critic of SAC+AE for the pretraining: one encoder (convolutions, fc, LayerNorm, tanh)
// shared by two ReLU MLP heads Q1, Q2 on concat(features, action), all in one parameter buffer
// (encoder first), in either precision; its J_SUR over every parameter, encoder included; its NTK.
// Files are the pixel agent's critic files (sac::PixelSacAgent::save_critic: pytorch_sac_ae's
// Critic state_dict, format ntk_sac.pixel_critic), so a pixel run starts from what this writes.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "ntk_sac/nn/conv.h"
#include "ntk_sac/nn/network.h"
#include "ntk_sac/pretrain/objective.h"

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

/// A fresh critic initialised exactly as sac::PixelSacAgent's with the same seed (pytorch_sac_ae's
/// weight_init), so a pretrained run and its baseline start from the same critic.
template <typename T>
std::unique_ptr<PixelCritic<T>> make_pixel_critic(const PixelCriticSpec& spec, std::uint64_t seed);
/// Saves as a pixel critic file (F32, atomically); nn::CheckpointError names the file.
template <typename T>
void save_pixel_critic(const std::string& path, const PixelCritic<T>& critic);
/// Loads a pixel critic file; nn::CheckpointError names the file and the problem (a state
/// critic, a whole agent, a missing or misshapen tensor, bad metadata).
template <typename T>
std::unique_ptr<PixelCritic<T>> load_pixel_critic(const std::string& path);
/// Whether a checkpoint's metadata says it is a pixel critic (false for unreadable files).
bool is_pixel_critic_file(const std::string& path);

/// J_SUR (Eq. 12) of both heads on a batch [x; x'] (2B rows of frame stacks and actions):
/// J = J_1 + J_2, J_k Eq. 12 for Q_k as a function of the parameters it depends on (the shared
/// encoder and head k), with one U over all the critic's parameters, so S_k = ||U_enc||^2 +
/// ||U_k||^2. Its exact gradient over every parameter, encoder included, is, as for one head,
/// the backward pass at theta + mu U minus the one at theta with per-sample output weights
/// (objective.h) of each head: two forward and two backward passes of the critic over 2B rows.
template <typename T>
class PixelSurrogateObjective {
 public:
  explicit PixelSurrogateObjective(const PixelCriticSpec& spec) : twin_(spec) {}
  /// Returns {J_1, J_2}; grad (size num_parameters()) gets grad J.
  std::array<double, 2> evaluate(PixelCritic<T>& critic, const nn::Matrix<T>& obs2,
                                 const nn::Matrix<T>& action2, const nn::Vector<T>& u,
                                 const ObjectiveCoefficients& c, nn::Vector<T>& grad);

 private:
  PixelCritic<T> twin_;
  std::array<nn::Matrix<T>, 2> weights_;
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
