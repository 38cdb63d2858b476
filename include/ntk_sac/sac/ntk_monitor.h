// The critic's NTK during training: every ntk_every updates the training loop measures the
// empirical NTK of Q1 on a fixed probe of transitions (pretrain/ntk.h, as `ntk_sac ntk` computes
// it; a pixel critic's, encoder included, by pretrain/pixel_ntk.h as the pretraining does) and the
// TD interference of Bengio, Pineau and Precup (2020, "Interference and generalization
// in temporal difference learning"), so that a run shows whether the pretraining's structure
// survives SAC.
//
// The probe: ntk_probe transitions drawn without replacement from the replay buffer, with a
// generator of its own seeded by the run's seed, when the first update is due (after the seed
// steps, whose actions do not depend on the critic, so that runs of one seed share it; a pixel
// run's holds frame stacks, as floats / 255). It is
// written to ntk_probe.safetensors (state_action, obs, action, reward, next_obs, not_done), which
// `ntk_sac ntk --probe` reads.
//
// TD interference: with the semi-gradient of the squared TD error L_i = delta_i^2 / 2, an update on
// transition i changes L_j to first order by -lr rho_ij, rho_ij = delta_i delta_j K_ij. Reported:
// the mean of rho_ij over pairs i != j (positive: updates generalise across the probe, negative:
// they interfere), and that mean over the mean of rho_ii (scale-free). delta_i uses the
// deterministic next action tanh(mu(s')) and no entropy term, so it depends on nothing random:
// delta_i = r_i + gamma not_done_i min(Q1', Q2')(s'_i, tanh(mu(s'_i))) - Q1(s_i, a_i).
#pragma once

#include <cstdint>
#include <string>

#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/nn/tensor.h"
#include "ntk_sac/pretrain/ntk.h"

namespace ntk_sac::sac {

class SacAgent;
class PixelSacAgent;
class ReplayBuffer;
class FrameReplayBuffer;

/// One ntk.csv row.
struct NtkRecord {
  std::int64_t step = 0, updates = 0;
  pretrain::NtkMetrics metrics;      ///< of Q1 on the probe
  double td_interference = 0;        ///< mean over i != j of delta_i delta_j K_ij
  double td_interference_ratio = 0;  ///< td_interference / mean_i delta_i^2 K_ii
};

/// The header of ntk.csv and a record as its row.
extern const char* const kNtkHeader;
std::string ntk_row(const NtkRecord& r);

/// The probe's transitions, one per row.
struct NtkProbe {
  nn::MatrixF obs, action, reward, next_obs, not_done;  // n x O, n x A, n x 1, n x O, n x 1
  std::string task;                                     ///< of the run (a probe file's metadata)
  int size() const { return int(obs.rows()); }
  /// concat(obs, action) in double: the rows the NTK is computed on.
  nn::MatrixD state_action() const;
  /// Tensors under `prefix` ("" for ntk_probe.safetensors, "ntk_probe." in checkpoints).
  void add_to(nn::SafeTensors& st, const std::string& prefix) const;
  void read_from(const nn::SafeTensors& st, const std::string& prefix, int obs_dim, int action_dim);
};

/// n transitions drawn without replacement (all of them if the buffer holds fewer), in the order
/// drawn, with a generator seeded from `seed`.
NtkProbe draw_ntk_probe(const ReplayBuffer& replay, int n, std::uint64_t seed);
NtkProbe draw_ntk_probe(const FrameReplayBuffer& replay, int n, std::uint64_t seed);

/// Writes the probe as ntk_probe.safetensors (atomically), metadata format ntk_sac.ntk_probe.
void save_ntk_probe(const std::string& path, const NtkProbe& probe, const std::string& task);
/// Reads a probe file; nn::CheckpointError naming the file if it is not one.
NtkProbe load_ntk_probe(const std::string& path);

/// The NTK metrics (gamma 0.99, delta 0.01 as `ntk_sac ntk`) and the TD interference of the agent's
/// Q1 on the probe, computed in double precision on copies of its networks.
NtkRecord measure_ntk(const SacAgent& agent, const NtkProbe& probe);
/// The same for the pixel agent's Q1 over all its parameters, encoder included, in float (as the
/// pretraining computes a pixel critic's NTK at mu >= 1e-4), on copies of its critic and target
/// critic; the next actions are the agent's deterministic ones.
NtkRecord measure_ntk(PixelSacAgent& agent, const NtkProbe& probe);

}  // namespace ntk_sac::sac
