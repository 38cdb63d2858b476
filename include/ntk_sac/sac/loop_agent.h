// What the training loop (training_loop.h) drives: one interface over the state SAC agent
// (agent.h: observations are the task's state) and the pixel SAC+AE agent (pixel_agent.h:
// observations are 8-bit frames of the task's camera, stacked here, as SAC-AE's FrameStack does).
// The loop shows each observation of an episode and asks for actions; the agent stores the
// transitions of training episodes in its replay buffer.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/sac/agent.h"
#include "ntk_sac/sac/config.h"
#include "ntk_sac/sac/ntk_monitor.h"
#include "ntk_sac/sac/pixel_agent.h"

namespace ntk_sac::sac {

/// What the environment shows the loop: the first observation of an episode, or the observation
/// after the loop's last action with that step's reward and flags.
struct EnvStep {
  const float* observation = nullptr;   ///< state runs: obs_dim values
  const std::uint8_t* frame = nullptr;  ///< pixel runs: 3 x H x W bytes, channels first
  double reward = 0;                    ///< of the step that led here (0 after a reset)
  bool first = false;                   ///< right after a reset
  bool terminal = false;                ///< a true terminal state (no bootstrap)
  bool episode_over = false;            ///< terminal, time limit or unstable
  bool unstable = false;                ///< the simulation failed: drop this transition
};

class LoopAgent {
 public:
  virtual ~LoopAgent() = default;
  /// The first observation of an episode; `store`: its transitions go to the replay buffer.
  virtual void begin_episode(const EnvStep& first, bool store) = 0;
  /// The observation after `action`; stores the transition when `store`.
  virtual void observe(const float* action, const EnvStep& next, bool store) = 0;
  /// The action for the last observation: tanh(mu) when deterministic, else the training action
  /// at training step `step` (uniform during the seed steps).
  virtual void choose(bool deterministic, std::int64_t step, float* action) = 0;
  /// Updates due at training step `step` (each one update(step) call).
  virtual std::int64_t updates_at(std::int64_t step) const {
    (void)step;
    return 1;
  }
  /// One update at training step `step`; false while there is none (seed steps).
  virtual bool update(std::int64_t step, UpdateStats* stats) = 0;
  virtual double alpha() const = 0;
  /// Transitions that can be sampled.
  virtual std::int64_t replay_size() const = 0;
  /// Floats per observation (an NTK probe's obs columns).
  virtual int observation_size() const = 0;
  /// The NTK monitor's probe drawn from the replay buffer, and Q1's NTK and TD interference on it
  /// (ntk_monitor.h).
  virtual NtkProbe draw_ntk_probe(int n, std::uint64_t seed) const = 0;
  virtual NtkRecord measure_ntk(const NtkProbe& probe) = 0;
  /// The whole agent (networks, optimisers, generators; the replay buffer when `with_replay`).
  virtual void save(nn::SafeTensors& st, bool with_replay) const = 0;
  /// What save() wrote; nn::CheckpointError naming the file and what does not fit this agent
  /// (a pixel checkpoint for a state agent and the reverse included).
  virtual void load(const nn::SafeTensors& st, bool with_replay) = 0;
};

/// The state agent (obs_dim floats per observation).
class StateLoopAgent : public LoopAgent {
 public:
  StateLoopAgent(int obs_dim, int action_dim, const SacConfig& config, std::uint64_t seed,
                 int episode_length);
  SacAgent& agent() { return agent_; }

  void begin_episode(const EnvStep& first, bool store) override;
  void observe(const float* action, const EnvStep& next, bool store) override;
  void choose(bool deterministic, std::int64_t step, float* action) override;
  bool update(std::int64_t step, UpdateStats* stats) override;
  double alpha() const override { return agent_.alpha(); }
  std::int64_t replay_size() const override { return agent_.replay().size(); }
  int observation_size() const override { return agent_.replay().obs_dim(); }
  NtkProbe draw_ntk_probe(int n, std::uint64_t seed) const override;
  NtkRecord measure_ntk(const NtkProbe& probe) override;
  void save(nn::SafeTensors& st, bool with_replay) const override;
  void load(const nn::SafeTensors& st, bool with_replay) override;

 private:
  SacAgent agent_;
  std::vector<float> obs_;  // the last observation
};

/// The pixel agent: frames of config.frame() in, stacks of config.frame_stack built here (the
/// episode's first frame repeated before its start) and given to the agent as floats / 255.
class PixelLoopAgent : public LoopAgent {
 public:
  PixelLoopAgent(int action_dim, const PixelSacConfig& config, std::uint64_t seed);
  PixelSacAgent& agent() { return agent_; }

  void begin_episode(const EnvStep& first, bool store) override;
  void observe(const float* action, const EnvStep& next, bool store) override;
  void choose(bool deterministic, std::int64_t step, float* action) override;
  /// pytorch_sac_ae's train.py: init_steps updates at once when the step count reaches
  /// init_steps (each at that step), then one per step.
  std::int64_t updates_at(std::int64_t step) const override;
  bool update(std::int64_t step, UpdateStats* stats) override;
  double alpha() const override { return agent_.alpha(); }
  std::int64_t replay_size() const override;
  int observation_size() const override { return agent_.observation_size(); }
  NtkProbe draw_ntk_probe(int n, std::uint64_t seed) const override;
  NtkRecord measure_ntk(const NtkProbe& probe) override;
  void save(nn::SafeTensors& st, bool with_replay) const override;
  void load(const nn::SafeTensors& st, bool with_replay) override;

 private:
  void push(const std::uint8_t* frame);

  PixelSacAgent agent_;
  int frame_size_;
  std::vector<float> stack_;  // frame_stack frames / 255, oldest first
};

}  // namespace ntk_sac::sac
