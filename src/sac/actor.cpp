#include "ntk_sac/sac/actor.h"

#include <cmath>
#include <stdexcept>

#include "ntk_sac/sac/squashed_gaussian.h"

namespace ntk_sac::sac {

nn::MlpSpec ActorSpec::mlp() const {
  nn::MlpSpec m;
  m.input_dim = obs_dim;
  m.hidden = hidden;
  m.output_dim = 2 * action_dim;
  m.activation = activation;
  m.fourier = features;
  return m;
}

Actor::Actor(const ActorSpec& spec) : spec_(spec), trunk_(nn::make_mlp<float>(spec.mlp())) {
  row_.resize(std::size_t(trunk_.num_layers()) + 1);
  for (int i = 0; i < trunk_.num_layers(); ++i)
    row_[std::size_t(i) + 1].resize(trunk_.layer(i).out_features());
  row_[0].resize(spec.obs_dim);
  eps_.resize(spec.action_dim);
}

void Actor::act(const float* obs, bool deterministic, Rng& rng, float* action) {
  row_[0] = nn::ConstVectorMap<float>(obs, spec_.obs_dim);
  for (int i = 0; i < trunk_.num_layers(); ++i) {
    const auto& layer = trunk_.layer(i);
    const nn::VectorF& x = row_[std::size_t(i)];
    nn::VectorF& y = row_[std::size_t(i) + 1];
    if (const auto* linear = dynamic_cast<const nn::Linear<float>*>(&layer)) {
      const int in = layer.in_features(), out = layer.out_features();
      y.noalias() = nn::ConstMatrixMap<float>(linear->weight(), out, in) * x;
      y += nn::ConstVectorMap<float>(linear->bias(), out);
    } else if (const auto* fourier = dynamic_cast<const nn::FourierFeatures<float>*>(&layer)) {
      fourier->forward_one(x, y);
    } else if (layer.type() == "relu") {
      y = x.cwiseMax(0.f);
    } else if (layer.type() == "tanh") {
      y = x.array().tanh();
    } else {
      throw std::logic_error("Actor::act: unsupported layer " + layer.type());
    }
  }
  const nn::VectorF& out = row_.back();
  const int a = spec_.action_dim;
  if (deterministic) {
    for (int i = 0; i < a; ++i) action[i] = std::tanh(out[i]);
    return;
  }
  fill_normal(eps_.data(), std::size_t(a), rng);
  for (int i = 0; i < a; ++i) {
    const float log_std = squash_log_std(out[a + i], spec_.log_std_min, spec_.log_std_max);
    const float u = out[i] + std::exp(log_std) * eps_[i];
    action[i] = std::clamp(std::tanh(u), -1.f, 1.f);
  }
}

void Actor::add_to(nn::SafeTensors& st, const std::string& prefix) const {
  st.add_network(trunk_, prefix + "trunk.");
}

void Actor::read_from(const nn::SafeTensors& st, const std::string& prefix) {
  st.read_network(trunk_, prefix + "trunk.");
}

}  // namespace ntk_sac::sac
