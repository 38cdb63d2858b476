// The tiny pixel run of the pixel training tests (test/sac, test/pretrain): SAC+AE on
// cartpole_balance from 16x16 frames at its PlaNet action repeat (8): episodes of 125 agent
// steps, so 300 steps are two whole training episodes and one cut, each followed by an
// evaluation; the updates start at step 40; the NTK monitored every 100 updates on 12 transitions.
#pragma once

#include <filesystem>

#include "ntk_sac/sac/config.h"

namespace ntk_sac::sac {

inline TrainConfig tiny_pixel_run(const std::filesystem::path& out) {
  TrainConfig c;
  c.task = "cartpole_balance";
  c.pixels = true;
  c.steps = 300;
  c.seed = 5;
  c.out = out.string();
  c.eval_every = 125;
  c.eval_episodes = 1;
  c.checkpoint_every = 1000;
  c.log_every = 25;
  c.threads = 1;
  c.pixel.image_size = 16;
  c.pixel.filters = 4;
  c.pixel.feature_dim = 8;
  c.pixel.hidden = {16};
  c.pixel.batch_size = 8;
  c.pixel.replay_capacity = 1000;
  c.pixel.init_steps = 40;
  c.ntk_every = 100;
  c.ntk_probe = 12;
  return c;
}

}  // namespace ntk_sac::sac
