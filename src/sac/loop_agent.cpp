#include "ntk_sac/sac/loop_agent.h"

#include <algorithm>
#include <cstring>

namespace ntk_sac::sac {

StateLoopAgent::StateLoopAgent(int obs_dim, int action_dim, const SacConfig& config,
                               std::uint64_t seed, int episode_length)
    : agent_(obs_dim, action_dim, config, seed, episode_length), obs_(std::size_t(obs_dim)) {}

void StateLoopAgent::begin_episode(const EnvStep& first, bool) {
  std::copy(first.observation, first.observation + obs_.size(), obs_.data());
}

void StateLoopAgent::observe(const float* action, const EnvStep& next, bool store) {
  // The replay buffer continues an episode whose next observation it holds (replay_buffer.h).
  if (store)
    agent_.observe(obs_.data(), action, float(next.reward), next.observation, next.terminal);
  std::copy(next.observation, next.observation + obs_.size(), obs_.data());
}

void StateLoopAgent::choose(bool deterministic, std::int64_t step, float* action) {
  if (deterministic) {
    agent_.act(obs_.data(), true, action);
  } else {
    agent_.explore(obs_.data(), step, action);
  }
}

bool StateLoopAgent::update(std::int64_t step, UpdateStats* stats) {
  return agent_.update(step, stats);
}

NtkProbe StateLoopAgent::draw_ntk_probe(int n, std::uint64_t seed) const {
  return sac::draw_ntk_probe(agent_.replay(), n, seed);
}

NtkRecord StateLoopAgent::measure_ntk(const NtkProbe& probe) {
  return sac::measure_ntk(agent_, probe);
}

void StateLoopAgent::save(nn::SafeTensors& st, bool with_replay) const {
  agent_.save(st, with_replay);
}

void StateLoopAgent::load(const nn::SafeTensors& st, bool with_replay) {
  const auto format = st.metadata.find("format");
  if (format != st.metadata.end() && format->second == "ntk_sac.pixel_sac_agent")
    throw nn::CheckpointError(st.source +
                              ": a pixel SAC agent's checkpoint; this run trains from the state "
                              "(pixels false)");
  agent_.load(st, with_replay);
}

PixelLoopAgent::PixelLoopAgent(int action_dim, const PixelSacConfig& config, std::uint64_t seed)
    : agent_(action_dim, config, seed),
      frame_size_(config.frame().size()),
      stack_(std::size_t(config.observation().size())) {}

void PixelLoopAgent::push(const std::uint8_t* frame) {
  std::copy(stack_.begin() + frame_size_, stack_.end(), stack_.begin());
  float* newest = stack_.data() + stack_.size() - std::size_t(frame_size_);
  for (int i = 0; i < frame_size_; ++i) newest[i] = float(frame[i]) * (1.f / 255.f);
}

void PixelLoopAgent::begin_episode(const EnvStep& first, bool store) {
  for (std::size_t k = 0; k < stack_.size() / std::size_t(frame_size_); ++k) push(first.frame);
  if (store) agent_.replay().begin_episode(first.frame);
}

void PixelLoopAgent::observe(const float* action, const EnvStep& next, bool store) {
  push(next.frame);
  if (store) agent_.replay().add(action, float(next.reward), next.terminal ? 0.f : 1.f, next.frame);
}

void PixelLoopAgent::choose(bool deterministic, std::int64_t step, float* action) {
  if (deterministic) {
    agent_.act(stack_.data(), true, action);
  } else {
    agent_.explore(stack_.data(), step, action);
  }
}

std::int64_t PixelLoopAgent::updates_at(std::int64_t step) const {
  const std::int64_t init = agent_.config().init_steps;
  return step == init && init > 0 ? init : 1;
}

bool PixelLoopAgent::update(std::int64_t step, UpdateStats* stats) {
  PixelUpdateStats pixel;
  const bool updated = agent_.update(step, &pixel);
  if (stats) *stats = pixel;
  return updated;
}

std::int64_t PixelLoopAgent::replay_size() const { return agent_.replay().size(); }

NtkProbe PixelLoopAgent::draw_ntk_probe(int n, std::uint64_t seed) const {
  return sac::draw_ntk_probe(agent_.replay(), n, seed);
}

NtkRecord PixelLoopAgent::measure_ntk(const NtkProbe& probe) {
  return sac::measure_ntk(agent_, probe);
}

void PixelLoopAgent::save(nn::SafeTensors& st, bool with_replay) const {
  agent_.save(st);
  if (with_replay) agent_.replay().save(st, "replay.");
}

void PixelLoopAgent::load(const nn::SafeTensors& st, bool with_replay) {
  agent_.load(st);  // refuses a state agent's checkpoint, naming it
  if (with_replay) agent_.replay().load(st, "replay.");
}

}  // namespace ntk_sac::sac
