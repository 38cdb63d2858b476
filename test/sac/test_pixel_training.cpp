// Pixel SAC+AE through the one training loop on frames of the task's camera: a short run end to
// end, interrupted and resumed as the same run bit for bit, and bad input refused before any work.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <sstream>

#include "common/errors.h"
#include "common/run_files.h"
#include "common/scratch_dir.h"
#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/sac/settings.h"
#include "ntk_sac/sac/training_loop.h"
#include "ntk_sac/tasks/task.h"
#include "tiny_pixel_run.h"

namespace ntk_sac::sac {
namespace {
using test::error_of;
namespace fs = std::filesystem;

using test::fresh_dir;

std::unique_ptr<tasks::Task> task_for(TrainConfig& c) {
  resolve_action_repeat(c);
  tasks::TaskOptions options;
  options.action_repeat = c.action_repeat;
  return tasks::make_task(c.task, options);
}

bool session(TrainConfig c, const std::function<bool(TrainingLoop&)>& stop = {}) {
  auto task = task_for(c);
  TrainingLoop loop(c, shape_of(*task, c.task, c.action_repeat, c.pixel.image_size));
  return run_in_process(loop, *task, [&] { return stop && stop(loop); });
}

// The first message of what `make` throws.
// A pixel critic file (what `pretrain` on a pixel bag writes) starts a pixel run: the run's
// critic_init.safetensors is that critic, and it moved the agent's initial critic.
TEST(PixelTraining, StartsFromAPixelCriticFile) {
  const fs::path dir = fresh_dir("critic_init"), plain = fresh_dir("critic_init_plain");
  TrainConfig c = tiny_pixel_run(dir);
  c.steps = 20;  // before the first update
  PixelSacConfig other = c.pixel_agent();
  nn::SafeTensors start;
  PixelSacAgent(1, other, c.seed + 1).save_critic(start);  // another seed: other values
  fs::create_directories(plain);
  const std::string file = (plain / "pixel_critic.safetensors").string();
  nn::save_safetensors(file, start);
  c.critic_init = file;
  ASSERT_TRUE(session(c));
  const auto used = nn::load_safetensors((dir / "critic_init.safetensors").string());
  for (const auto& [name, tensor] : start.tensors()) {
    ASSERT_TRUE(used.contains(name)) << name;
    EXPECT_EQ(used.tensors().at(name).bytes, tensor.bytes) << name;
  }
  TrainConfig p = tiny_pixel_run(plain / "run");
  p.steps = 20;
  ASSERT_TRUE(session(p));
  const auto own = nn::load_safetensors((plain / "run" / "critic_init.safetensors").string());
  EXPECT_NE(own.tensors().at("encoder.fc.weight").bytes,
            start.tensors().at("encoder.fc.weight").bytes);
  fs::remove_all(dir);
  fs::remove_all(plain);
}

TEST(PixelTraining, ARunFromFramesWritesTheRunDirectory) {
  const fs::path dir = fresh_dir("run");
  ASSERT_TRUE(session(tiny_pixel_run(dir)));
  std::istringstream eval(test::read_file(dir / "eval.csv"));
  std::string line;
  std::getline(eval, line);
  EXPECT_EQ(line, "step,mean_return,return_1");
  std::vector<long> steps;
  while (std::getline(eval, line)) steps.push_back(std::stol(line));
  EXPECT_EQ(steps, (std::vector<long>{125, 250, 300}));
  EXPECT_NE(test::read_file(dir / "config.yaml").find("action_repeat: 8"), std::string::npos);
  EXPECT_NE(test::read_file(dir / "config.yaml").find("pixels: true"), std::string::npos);
  // 300 steps, a row every 25; updates from step 40 on move the critic loss off zero.
  std::istringstream train(test::read_file(dir / "train.csv"));
  int rows = 0;
  double last_loss = 0;
  std::getline(train, line);
  while (std::getline(train, line)) {
    ++rows;
    std::stringstream row(line);
    std::vector<std::string> f;
    for (std::string x; std::getline(row, x, ',');) f.push_back(x);
    last_loss = std::stod(f[3]);
  }
  EXPECT_EQ(rows, 12);
  EXPECT_GT(last_loss, 0);
  const nn::SafeTensors st = nn::load_safetensors((dir / "checkpoint.safetensors").string());
  EXPECT_EQ(st.meta("format"), "ntk_sac.pixel_sac_agent");
  // pytorch_sac_ae's schedule: init_steps (40) updates at once at step 40, then one per step.
  EXPECT_EQ(st.meta("loop.updates"), std::to_string(40 + 300 - 41));
  EXPECT_TRUE(st.contains("critic.encoder.convs.0.weight"));
  EXPECT_TRUE(st.contains("decoder.deconvs.0.weight"));
  // Every training step stored one frame, and each episode its first.
  EXPECT_EQ(st.tensors().at("replay.frames").shape, (std::vector<std::int64_t>{303, 3, 16, 16}));
  EXPECT_FALSE(fs::exists(dir / "critic.safetensors"));  // state critic files only
  // The NTK monitor: before the first update (step 40), once 100 and 200 updates are done (before
  // the updates of steps 101 and 201), and the final critic.
  std::istringstream ntk(test::read_file(dir / "ntk.csv"));
  std::getline(ntk, line);
  EXPECT_EQ(line, kNtkHeader);
  std::vector<std::pair<long, long>> at;
  while (std::getline(ntk, line)) {
    std::stringstream row(line);
    std::string step, updates;
    std::getline(row, step, ',');
    std::getline(row, updates, ',');
    at.emplace_back(std::stol(step), std::stol(updates));
  }
  EXPECT_EQ(at, (std::vector<std::pair<long, long>>{{40, 0}, {101, 100}, {201, 200}, {300, 299}}));
  EXPECT_TRUE(fs::exists(dir / "ntk_probe.safetensors"));
  fs::remove_all(dir);
}

TEST(PixelTraining, InterruptedAndResumedIsTheSameRunBitForBit) {
  const fs::path a = fresh_dir("straight"), b = fresh_dir("resumed");
  ASSERT_TRUE(session(tiny_pixel_run(a)));
  // Mid training episode after updates began, then mid evaluation, then to the end.
  int calls = 0;
  EXPECT_FALSE(session(tiny_pixel_run(b), [&](TrainingLoop&) { return ++calls == 97; }));
  int at_250 = 0;  // observations seen at step 250: the evaluation after the second episode
  EXPECT_FALSE(session(tiny_pixel_run(b), [&](TrainingLoop& loop) {
    return loop.step() == 250 && !loop.replaying() && ++at_250 == 60;
  }));
  ASSERT_TRUE(session(tiny_pixel_run(b)));
  test::expect_same_logs(a, b, {"ntk.csv"});
  const nn::SafeTensors x = nn::load_safetensors((a / "checkpoint.safetensors").string());
  const nn::SafeTensors y = nn::load_safetensors((b / "checkpoint.safetensors").string());
  for (const char* name : {"critic.encoder.convs.0.weight", "critic.Q1.trunk.0.weight",
                           "actor.trunk.2.weight", "decoder.fc.weight", "replay.frames"})
    EXPECT_EQ(x.tensors().at(name).bytes, y.tensors().at(name).bytes) << name;
  fs::remove_all(a);
  fs::remove_all(b);
}

// An edited optimiser step count in the checkpoint (here negative, or not a number) stops the
// resume, naming the file and the key, as the state agent's does.
TEST(PixelTraining, CheckpointOptimizerStepsOutOfRangeAreRefused) {
  const fs::path dir = fresh_dir("metadata");
  TrainConfig c = tiny_pixel_run(dir);
  c.steps = 60;
  ASSERT_TRUE(session(c));
  const std::string path = (dir / "checkpoint.safetensors").string();
  const nn::SafeTensors good = nn::load_safetensors(path);
  c.steps = 80;
  for (const auto& [key, value] : std::vector<std::pair<std::string, std::string>>{
           {"critic_optimizer.step", "-3"},
           {"encoder_optimizer.step", "x"},
           {"decoder_optimizer.step", "99999999999999999999"},
       }) {
    nn::SafeTensors bad = good;
    bad.metadata[key] = value;
    nn::save_safetensors(path, bad);
    const std::string error = error_of([&] { session(c); });
    EXPECT_NE(error.find(key), std::string::npos) << key << " = " << value << ": " << error;
    EXPECT_NE(error.find(path), std::string::npos) << key << " = " << value << ": " << error;
  }
  nn::save_safetensors(path, good);
  EXPECT_TRUE(session(c));
  fs::remove_all(dir);
}

TEST(PixelTraining, BadInputIsRefusedBeforeAnyWork) {
  const fs::path pixel_dir = fresh_dir("bad_pixel"), state_dir = fresh_dir("bad_state");
  TrainConfig pixel = tiny_pixel_run(pixel_dir);
  pixel.steps = 60;
  ASSERT_TRUE(session(pixel));
  TrainConfig state = pixel;
  state.pixels = false;
  state.action_repeat = 8;
  state.out = state_dir.string();
  state.sac.hidden = {8};
  state.sac.batch_size = 8;
  state.sac.num_seed_steps = 20;
  state.ntk_every = 0;
  ASSERT_TRUE(session(state));

  // The same directory with other settings: the differences named.
  TrainConfig other_stack = pixel;
  other_stack.pixel.frame_stack = 4;
  EXPECT_NE(error_of([&] { session(other_stack); }).find("frame_stack: saved 3, given 4"),
            std::string::npos);
  TrainConfig as_state = pixel;
  as_state.pixels = false;
  EXPECT_NE(error_of([&] { session(as_state); }).find("pixels: saved true, given false"),
            std::string::npos);
  // A checkpoint of the other kind under the run's own settings.
  const fs::path swapped = fresh_dir("swapped");
  fs::create_directories(swapped);
  fs::copy_file(state_dir / "config.yaml", swapped / "config.yaml");
  for (const char* csv : {"eval.csv", "train.csv", "episodes.csv"})
    fs::copy_file(state_dir / csv, swapped / csv);
  fs::copy_file(pixel_dir / "checkpoint.safetensors", swapped / "checkpoint.safetensors");
  state.out = swapped.string();
  EXPECT_NE(error_of([&] { session(state); }).find("a pixel SAC agent's checkpoint"),
            std::string::npos);
  fs::remove(swapped / "checkpoint.safetensors");
  fs::copy_file(state_dir / "checkpoint.safetensors", swapped / "checkpoint.safetensors");
  fs::copy_file(pixel_dir / "config.yaml", swapped / "config.yaml",
                fs::copy_options::overwrite_existing);
  pixel.out = swapped.string();
  EXPECT_NE(error_of([&] { session(pixel); }).find("not a pixel SAC agent"), std::string::npos);

  // Frames of another size than the settings', a critic file, a task without a preset.
  const fs::path fresh_out = fresh_dir("fresh");
  TrainConfig fresh = tiny_pixel_run(fresh_out);
  auto task = task_for(fresh);
  EXPECT_NE(error_of([&] {
              TrainingLoop loop(fresh, shape_of(*task, fresh.task, 8, 84));
            }).find("image_size: the settings give 16 but the environment's frames are 84"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(fresh_out));  // refused before the run directory was made
  fresh.critic_init = (state_dir / "critic.safetensors").string();  // a state critic
  EXPECT_NE(error_of([&] {
              TrainingLoop loop(fresh, shape_of(*task, fresh.task, 8, 16));
            }).find("state critic"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(fresh_out));
  TrainConfig pendulum = tiny_pixel_run(fresh_dir("pendulum"));
  pendulum.task = "pendulum_swingup";
  EXPECT_NE(error_of([&] {
              resolve_action_repeat(pendulum);
            }).find("no pixel action repeat for task 'pendulum_swingup'"),
            std::string::npos);
  for (const fs::path& d : {pixel_dir, state_dir, swapped}) fs::remove_all(d);
}

}  // namespace
}  // namespace ntk_sac::sac
