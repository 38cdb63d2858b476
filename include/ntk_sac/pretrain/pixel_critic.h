// The pixel critic of SAC+AE (pixel_ntk.h) for the pretraining: a fresh one, its files, and its
// J_SUR over every parameter, encoder included.
// Files are the pixel agent's critic files (sac::PixelSacAgent::save_critic: pytorch_sac_ae's
// Critic state_dict, format ntk_sac.pixel_critic), so a pixel run starts from what this writes.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "ntk_sac/nn/network.h"
#include "ntk_sac/pretrain/objective.h"
#include "ntk_sac/pretrain/pixel_ntk.h"
#include "ntk_sac/sac/config.h"

namespace ntk_sac::pretrain {

/// The pixel agent a critic of this spec belongs to (no decoder, the smallest replay): it defines
/// the critic's initialisation and its file's names and metadata.
sac::PixelSacConfig pixel_agent_config(const PixelCriticSpec& spec);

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

}  // namespace ntk_sac::pretrain
