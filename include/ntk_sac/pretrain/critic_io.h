// The double critic the pretraining works on, in either precision: two independent Q heads on
// concat(obs, action). Files are the SAC library's critic files (sac/critic.h: Q1.*, Q2.* F32
// tensors as pytorch_sac's DoubleQCritic state_dict, metadata obs_dim, action_dim, hidden,
// activation), so `ntk_sac train --critic-init` loads what `ntk_sac pretrain` writes.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>

#include "ntk_sac/sac/critic.h"

namespace ntk_sac::pretrain {

using CriticSpec = sac::CriticSpec;

template <typename T>
struct DoubleCritic {
  CriticSpec spec;
  std::array<nn::Network<T>, 2> q;
  std::map<std::string, std::string> metadata;  ///< extra metadata read or to write
};

/// Both heads initialised exactly as the SAC agent's critic with the same seed (pytorch_sac's
/// weight_init in float: orthogonal weights, zero biases; Q1 then Q2 from one generator, so each
/// head has its own draw), converted to T.
template <typename T>
DoubleCritic<T> make_critic(const CriticSpec& spec, std::uint64_t seed);

/// Saves (F32, atomically) through sac::save_critic; nn::CheckpointError names the file.
template <typename T>
void save_critic(const std::string& path, const DoubleCritic<T>& critic);
/// Loads a critic file with its metadata; nn::CheckpointError names the file and the problem.
template <typename T>
DoubleCritic<T> load_critic(const std::string& path);

}  // namespace ntk_sac::pretrain
