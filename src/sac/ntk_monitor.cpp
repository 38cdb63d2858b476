#include "ntk_sac/sac/ntk_monitor.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "ntk_sac/nn/mlp.h"
#include "ntk_sac/pretrain/pixel_ntk.h"
#include "ntk_sac/sac/agent.h"
#include "ntk_sac/sac/pixel_agent.h"

namespace ntk_sac::sac {

const char* const kNtkHeader =
    "step,updates,mean_diagonal,mean_abs_off_diagonal,ratio,condition7_fraction,effective_rank,"
    "td_interference,td_interference_ratio";

std::string ntk_row(const NtkRecord& r) {
  char row[320];
  std::snprintf(row, sizeof row, "%lld,%lld,%.9g,%.9g,%.9g,%.6g,%d,%.9g,%.9g",
                static_cast<long long>(r.step), static_cast<long long>(r.updates),
                r.metrics.mean_diagonal, r.metrics.mean_abs_off_diagonal, r.metrics.ratio,
                r.metrics.condition7_fraction, r.metrics.effective_rank, r.td_interference,
                r.td_interference_ratio);
  return row;
}

nn::MatrixD NtkProbe::state_action() const {
  nn::MatrixD x(obs.rows(), obs.cols() + action.cols());
  x << obs.cast<double>(), action.cast<double>();
  return x;
}

void NtkProbe::add_to(nn::SafeTensors& st, const std::string& prefix) const {
  const std::int64_t n = size();
  st.add(prefix + "obs", {n, obs.cols()}, obs.data());
  st.add(prefix + "action", {n, action.cols()}, action.data());
  st.add(prefix + "reward", {n}, reward.data());
  st.add(prefix + "next_obs", {n, next_obs.cols()}, next_obs.data());
  st.add(prefix + "not_done", {n}, not_done.data());
}

void NtkProbe::read_from(const nn::SafeTensors& st, const std::string& prefix, int obs_dim,
                         int action_dim) {
  const auto it = st.tensors().find(prefix + "reward");
  if (it == st.tensors().end() || it->second.shape.size() != 1)
    throw nn::CheckpointError(st.source + ": no NTK probe (" + prefix + "reward)");
  const std::int64_t n = it->second.shape[0];
  obs.resize(n, obs_dim);
  action.resize(n, action_dim);
  reward.resize(n, 1);
  next_obs.resize(n, obs_dim);
  not_done.resize(n, 1);
  st.read(prefix + "obs", {n, obs_dim}, obs.data());
  st.read(prefix + "action", {n, action_dim}, action.data());
  st.read(prefix + "reward", {n}, reward.data());
  st.read(prefix + "next_obs", {n, obs_dim}, next_obs.data());
  st.read(prefix + "not_done", {n}, not_done.data());
  for (const auto* m : {&obs, &action, &reward, &next_obs, &not_done})
    if (!m->allFinite())
      throw nn::CheckpointError(st.source + ": the NTK probe (" + prefix +
                                "*) holds non-finite values");
}

namespace {

// n distinct transitions of a replay buffer of either kind, its transitions indexed 0..size()-1.
template <typename Buffer>
NtkProbe draw(const Buffer& replay, int o, int n, std::uint64_t seed) {
  const std::int64_t available = replay.size();
  n = int(std::min<std::int64_t>(n, available));
  // A partial Fisher-Yates shuffle of the transition indices: n distinct ones.
  std::vector<std::int64_t> order{};
  order.resize(std::size_t(available));
  std::iota(order.begin(), order.end(), 0);
  Rng rng(derive_seed(seed, 0x6e746b));  // a stream of its own ("ntk")
  NtkProbe p;
  const int a = replay.action_dim();
  p.obs.resize(n, o);
  p.action.resize(n, a);
  p.reward.resize(n, 1);
  p.next_obs.resize(n, o);
  p.not_done.resize(n, 1);
  for (int i = 0; i < n; ++i) {
    const auto j = std::int64_t(i) + std::int64_t(uniform_index(rng, std::uint64_t(available - i)));
    std::swap(order[std::size_t(i)], order[std::size_t(j)]);
    replay.transition(order[std::size_t(i)], p.obs.row(i).data(), p.action.row(i).data(),
                      &p.reward(i, 0), p.next_obs.row(i).data(), &p.not_done(i, 0));
  }
  return p;
}

// The TD interference of Q1 (ntk_monitor.h) from its kernel K and the TD errors delta.
void set_td_interference(NtkRecord& r, const nn::MatrixD& k, const nn::VectorD& delta) {
  const auto n = double(delta.size());
  const nn::MatrixD rho = delta.asDiagonal() * k * delta.asDiagonal();
  const double diagonal = rho.diagonal().sum();
  if (n > 1) r.td_interference = (rho.sum() - diagonal) / (n * (n - 1));
  if (diagonal != 0) r.td_interference_ratio = r.td_interference / (diagonal / n);
}

pretrain::PixelCriticSpec critic_spec(const PixelSacAgent& agent) {
  const PixelSacConfig& c = agent.config();
  pretrain::PixelCriticSpec s;
  s.action_dim = agent.action_dim();
  s.image_size = c.image_size;
  s.frame_stack = c.frame_stack;
  s.filters = c.filters;
  s.strides = c.strides;
  s.feature_dim = c.feature_dim;
  s.hidden = c.hidden;
  return s;
}

}  // namespace

NtkProbe draw_ntk_probe(const ReplayBuffer& replay, int n, std::uint64_t seed) {
  return draw(replay, replay.obs_dim(), n, seed);
}

NtkProbe draw_ntk_probe(const FrameReplayBuffer& replay, int n, std::uint64_t seed) {
  return draw(replay, replay.observation_size(), n, seed);
}

void save_ntk_probe(const std::string& path, const NtkProbe& probe, const std::string& task) {
  nn::SafeTensors st;
  st.metadata["format"] = "ntk_sac.ntk_probe";
  st.metadata["task"] = task;
  st.metadata["obs_dim"] = std::to_string(probe.obs.cols());
  st.metadata["action_dim"] = std::to_string(probe.action.cols());
  probe.add_to(st, "");
  const nn::MatrixF x = probe.state_action().cast<float>();
  st.add("state_action", {x.rows(), x.cols()}, x.data());
  nn::save_safetensors(path, st);
}

NtkProbe load_ntk_probe(const std::string& path) {
  const nn::SafeTensors st = nn::load_safetensors(path);
  if (st.metadata.count("format") == 0 || st.metadata.at("format") != "ntk_sac.ntk_probe")
    throw nn::CheckpointError(path +
                              ": not an NTK probe (metadata format is not ntk_sac.ntk_probe)");
  auto dim = [&](const char* key) {
    const std::string& v = st.meta(key);
    char* end = nullptr;
    const long d = std::strtol(v.c_str(), &end, 10);
    if (v.empty() || *end != '\0' || d <= 0 || d > 100000)
      throw nn::CheckpointError(path + ": metadata " + key + " '" + v + "' is not a dimension");
    return int(d);
  };
  NtkProbe p;
  p.read_from(st, "", dim("obs_dim"), dim("action_dim"));
  p.task = st.meta("task");
  return p;
}

NtkRecord measure_ntk(const SacAgent& agent, const NtkProbe& probe) {
  const CriticSpec spec = agent.critic_spec();
  auto copy = [](const nn::MlpSpec& s, const nn::Network<float>& from) {
    nn::Network<double> net = nn::make_mlp<double>(s);
    net.copy_parameters_from(from);
    return net;
  };
  nn::Network<double> q1 = copy(spec.mlp(), agent.critic().q1());
  nn::Network<double> target1 = copy(spec.mlp(), agent.critic_target().q1());
  nn::Network<double> target2 = copy(spec.mlp(), agent.critic_target().q2());
  nn::Network<double> actor = copy(agent.actor().spec().mlp(), agent.actor().trunk());

  const nn::MatrixD x = probe.state_action();
  NtkRecord r;
  const nn::MatrixD k = pretrain::ntk(q1, x);
  r.metrics = pretrain::ntk_metrics(k);

  const int n = probe.size(), o = int(probe.obs.cols()), a = int(probe.action.cols());
  nn::MatrixD next_sa(n, o + a);
  next_sa.leftCols(o) = probe.next_obs.cast<double>();
  next_sa.rightCols(a) = actor.forward(probe.next_obs.cast<double>()).leftCols(a).array().tanh();
  const nn::MatrixD next_q =
      target1.forward(next_sa).cwiseMin(nn::MatrixD(target2.forward(next_sa)));
  const nn::MatrixD q = q1.forward(x);
  const double gamma = agent.config().discount;
  nn::VectorD delta(n);
  for (int i = 0; i < n; ++i)
    delta[i] =
        double(probe.reward(i, 0)) + gamma * double(probe.not_done(i, 0)) * next_q(i, 0) - q(i, 0);
  set_td_interference(r, k, delta);
  return r;
}

NtkRecord measure_ntk(PixelSacAgent& agent, const NtkProbe& probe) {
  const pretrain::PixelCriticSpec spec = critic_spec(agent);
  pretrain::PixelCritic<float> critic(spec), target(spec);
  if (critic.num_parameters() != std::size_t(agent.critic_parameters().size()))
    throw std::logic_error("NTK monitor: the pixel critic's layout is not the agent's");
  critic.parameters() = agent.critic_parameters();
  target.parameters() = agent.target_parameters();
  NtkRecord r;
  const nn::MatrixD k = pretrain::pixel_ntk(critic, 0, probe.obs, probe.action);
  r.metrics = pretrain::ntk_metrics(k);

  const int n = probe.size();
  nn::MatrixF next_action(n, agent.action_dim());
  for (int i = 0; i < n; ++i)
    agent.act(probe.next_obs.row(i).data(), true, next_action.row(i).data());
  target.forward(probe.next_obs, next_action);
  const nn::MatrixF next_q = target.q(0).cwiseMin(target.q(1));
  critic.forward(probe.obs, probe.action);
  const double gamma = agent.config().discount;
  nn::VectorD delta(n);
  for (int i = 0; i < n; ++i)
    delta[i] = double(probe.reward(i, 0)) +
               gamma * double(probe.not_done(i, 0)) * double(next_q(i, 0)) -
               double(critic.q(0)(i, 0));
  set_td_interference(r, k, delta);
  return r;
}

}  // namespace ntk_sac::sac
