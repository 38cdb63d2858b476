// pytorch_sac's DoubleQCritic: two independent MLPs Q1, Q2 on concat(obs, action), one output
// each, with their parameters in one buffer (one Adam step, one soft update, one checkpoint).
//
// Critic files (safetensors, what `ntk_sac pretrain` writes and `ntk_sac train --critic-init`
// reads): tensors Q1.0.weight, Q1.0.bias, Q1.2.weight, ... Q2.* exactly as the torch module's
// state_dict, F32 (F64 is converted), and __metadata__ keys
//   obs_dim, action_dim   integers as text, e.g. "5", "1"
//   hidden                widths, e.g. "1024,1024"
//   activation            "relu" or "tanh"
//   features              "lff" or "rff" for Fourier-feature critics (FFN); absent: "none"
//   fourier_width         features of each head's Fourier layer (with features lff or rff)
//   fourier_scale         the scale W was drawn with (with features lff or rff)
//   format                "ntk_sac.double_q_critic" (written; not required on load)
// plus any extra keys the writer adds (task, provenance).
#pragma once

#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "ntk_sac/nn/mlp.h"
#include "ntk_sac/nn/network.h"
#include "ntk_sac/nn/safetensors.h"

namespace ntk_sac::sac {

struct CriticSpec {
  int obs_dim = 0;
  int action_dim = 0;
  std::vector<int> hidden{1024, 1024};
  nn::ActivationKind activation = nn::ActivationKind::kReLU;
  /// Fourier features on concat(obs, action) before the hidden layers (FFN); off by default.
  nn::FourierSpec features{};

  nn::MlpSpec mlp() const;  ///< one head: obs_dim + action_dim -> [features] -> hidden -> 1
  /// "obs 5, action 1, hidden 256,256, relu" (with ", lff 240" after the action for FFN)
  std::string describe() const;
  /// The architecture: the Fourier scale only draws the initial W, so it is not compared.
  bool operator==(const CriticSpec& o) const {
    return obs_dim == o.obs_dim && action_dim == o.action_dim && hidden == o.hidden &&
           activation == o.activation && features.kind == o.features.kind &&
           (!features.enabled() || features.width == o.features.width);
  }
  bool operator!=(const CriticSpec& o) const { return !(*this == o); }
};

class DoubleQCritic {
 public:
  explicit DoubleQCritic(const CriticSpec& spec);
  DoubleQCritic(const DoubleQCritic& other);  ///< deep copy (the target critic)
  DoubleQCritic& operator=(const DoubleQCritic&) = delete;

  const CriticSpec& spec() const { return spec_; }
  nn::Network<float>& q1() { return q1_; }
  nn::Network<float>& q2() { return q2_; }
  const nn::Network<float>& q1() const { return q1_; }
  const nn::Network<float>& q2() const { return q2_; }
  /// Q1 then Q2, one contiguous buffer each.
  nn::VectorMap<float> parameters() { return group_->parameters(); }
  nn::ConstVectorMap<float> parameters() const {
    return static_cast<const nn::ParameterGroup<float>&>(*group_).parameters();
  }
  nn::VectorMap<float> gradients() { return group_->gradients(); }
  void zero_grad() { group_->zero_grad(); }
  std::size_t num_parameters() const { return group_->size(); }
  /// pytorch_sac's weight_init: orthogonal weights, zero biases; Q1 first, then Q2.
  void initialize(std::mt19937_64& rng);

  /// Adds Q1.*, Q2.* under `prefix` (e.g. "critic."), and reads them back (shapes checked).
  void add_to(nn::SafeTensors& st, const std::string& prefix = {}) const;
  void read_from(const nn::SafeTensors& st, const std::string& prefix = {});

 private:
  CriticSpec spec_;
  nn::Network<float> q1_, q2_;
  std::unique_ptr<nn::ParameterGroup<float>> group_;
};

/// The gradient of weight * sum_i min(Q1_i, Q2_i) as torch.min gives it: each sample goes to the
/// head whose value is the smaller, half to each on a tie. The rows of head k go, in order, into
/// rows_k and their weights into the first rows of dq_k (sized for every sample beforehand);
/// nothing is allocated when rows_k have the capacity.
void split_min_gradient(const nn::MatrixF& q1, const nn::MatrixF& q2, float weight,
                        nn::RowIndices& rows1, nn::MatrixF& dq1, nn::RowIndices& rows2,
                        nn::MatrixF& dq2);

/// The metadata keys of a critic file for `spec` (plus "format").
std::map<std::string, std::string> critic_metadata(const CriticSpec& spec);
/// Architecture stored in a critic file's metadata; CheckpointError naming the file if missing or
/// malformed.
CriticSpec critic_spec_from_metadata(const nn::SafeTensors& st);
/// The architecture of a critic file, checked against its tensors before anything is allocated:
/// every tensor the metadata implies with its shape, no other tensor, and a network within
/// make_mlp's bounds. CheckpointError naming the file and the first disagreement otherwise.
CriticSpec critic_spec_of_file(const nn::SafeTensors& st);

/// Writes a critic file (atomically). `extra` metadata is added (it cannot override the
/// architecture keys). The double overload is for critics trained in double precision: values
/// are stored as F32, the dtype the agent trains in.
void save_critic(const std::string& path, const DoubleQCritic& critic,
                 const std::map<std::string, std::string>& extra = {});
void save_critic(const std::string& path, const CriticSpec& spec, const nn::Network<float>& q1,
                 const nn::Network<float>& q2,
                 const std::map<std::string, std::string>& extra = {});
void save_critic(const std::string& path, const CriticSpec& spec, const nn::Network<double>& q1,
                 const nn::Network<double>& q2,
                 const std::map<std::string, std::string>& extra = {});

/// Reads a critic file with the architecture its metadata states.
DoubleQCritic load_critic(const std::string& path);
/// Reads a critic file into `critic`, which must have the same architecture; otherwise a
/// CheckpointError naming the file and both architectures.
void load_critic(const std::string& path, DoubleQCritic& critic);
/// Only the architecture check of load_critic(path, critic), for validating input up front.
void check_critic_file(const std::string& path, const CriticSpec& expected);

}  // namespace ntk_sac::sac
