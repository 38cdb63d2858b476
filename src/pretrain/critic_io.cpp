#include "ntk_sac/pretrain/critic_io.h"

#include <random>
#include <stdexcept>

namespace ntk_sac::pretrain {

template <typename T>
DoubleCritic<T> make_critic(const CriticSpec& spec, std::uint64_t seed) {
  if (spec.obs_dim <= 0 || spec.action_dim <= 0)
    throw std::invalid_argument("critic: obs_dim and action_dim must be positive");
  sac::DoubleQCritic f(spec);
  std::mt19937_64 rng(seed);
  f.initialize(rng);
  DoubleCritic<T> c;
  c.spec = spec;
  for (int h = 0; h < 2; ++h) {
    c.q[std::size_t(h)] = nn::make_mlp<T>(spec.mlp());
    c.q[std::size_t(h)].copy_parameters_from(h == 0 ? f.q1() : f.q2());
  }
  return c;
}

template <typename T>
void save_critic(const std::string& path, const DoubleCritic<T>& critic) {
  sac::save_critic(path, critic.spec, critic.q[0], critic.q[1], critic.metadata);
}

template <typename T>
DoubleCritic<T> load_critic(const std::string& path) {
  const nn::SafeTensors st = nn::load_safetensors(path);
  sac::DoubleQCritic f(sac::critic_spec_of_file(st));
  f.read_from(st);
  DoubleCritic<T> c;
  c.spec = f.spec();
  for (int h = 0; h < 2; ++h) {
    c.q[std::size_t(h)] = nn::make_mlp<T>(c.spec.mlp());
    c.q[std::size_t(h)].copy_parameters_from(h == 0 ? f.q1() : f.q2());
  }
  c.metadata = st.metadata;
  return c;
}

template DoubleCritic<float> make_critic<float>(const CriticSpec&, std::uint64_t);
template DoubleCritic<double> make_critic<double>(const CriticSpec&, std::uint64_t);
template void save_critic<float>(const std::string&, const DoubleCritic<float>&);
template void save_critic<double>(const std::string&, const DoubleCritic<double>&);
template DoubleCritic<float> load_critic<float>(const std::string&);
template DoubleCritic<double> load_critic<double>(const std::string&);

}  // namespace ntk_sac::pretrain
