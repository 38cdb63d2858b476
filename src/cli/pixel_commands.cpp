// `ntk_sac pixel-outputs`: what a pixel SAC+AE checkpoint computes on frames of its own replay
// buffer, written out so that another implementation can be checked against it
// (scripts/load_pytorch_sac_ae.py loads the same checkpoint into pytorch_sac_ae's modules).
#include <cstdio>
#include <memory>
#include <utility>

#include "commands.h"
#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/sac/pixel_agent.h"
#include "ntk_sac/sac/random.h"

namespace ntk_sac::cli {
namespace {

struct PixelOutputsArgs {
  std::string checkpoint, out;
  int n = 16;
  std::uint64_t seed = 0;
};

// The architecture the checkpoint's metadata records (PixelSacAgent::load checks each again).
sac::PixelSacConfig config_of(const nn::SafeTensors& st, int batch) {
  auto number = [&](const char* key) {
    try {
      return std::stoi(st.meta(key));
    } catch (const std::logic_error&) {
      throw nn::CheckpointError(st.source + ": metadata " + key + " '" + st.meta(key) +
                                "' is not a number");
    }
  };
  sac::PixelSacConfig c;
  c.image_size = number("image_size");
  c.frame_stack = number("frame_stack");
  c.filters = number("filters");
  c.feature_dim = number("feature_dim");
  try {
    c.strides = nn::parse_widths(st.meta("strides"));
    c.hidden = nn::parse_widths(st.meta("hidden"));
  } catch (const std::invalid_argument& e) {
    throw nn::CheckpointError(st.source + ": " + e.what());
  }
  c.decoder = st.meta("decoder") == "pixel";
  c.replay_capacity = std::stoll(st.meta("replay.capacity"));
  c.batch_size = batch;
  return c;
}

void run(const PixelOutputsArgs& a) {
  nn::SafeTensors st;
  std::unique_ptr<sac::PixelSacAgent> agent;
  try {
    st = nn::load_safetensors(a.checkpoint);
    if (st.metadata["format"] != "ntk_sac.pixel_sac_agent")
      throw nn::CheckpointError(a.checkpoint + ": not a pixel SAC agent's checkpoint (format '" +
                                st.metadata["format"] + "')");
    if (!st.metadata.count("replay.capacity"))
      throw nn::CheckpointError(a.checkpoint + ": holds no replay buffer to take frames from");
    agent = std::make_unique<sac::PixelSacAgent>(std::stoi(st.meta("action_dim")),
                                                 config_of(st, a.n), a.seed);
    agent->load(st);
    agent->replay().load(st, "replay.");
  } catch (const std::exception& e) {
    throw UsageError(std::string("pixel-outputs: ") + e.what());
  }
  if (agent->replay().size() == 0)
    throw UsageError("pixel-outputs: " + a.checkpoint + " holds no transition to sample");
  require_writable_output("pixel-outputs", "--out", a.out);

  const int b = a.n, o = agent->observation_size(), act = agent->action_dim();
  sac::Rng rng(a.seed);
  sac::Batch batch;
  batch.resize(b, o, act);
  agent->replay().sample(batch, rng);
  nn::MatrixF next_eps(b, act), eps(b, act), dequantise(b, o), action(b, act);
  sac::fill_normal(next_eps.data(), std::size_t(next_eps.size()), rng);
  sac::fill_normal(eps.data(), std::size_t(eps.size()), rng);
  for (Eigen::Index i = 0; i < dequantise.size(); ++i)
    dequantise.data()[i] = float(sac::uniform01(rng));
  for (int i = 0; i < b; ++i) {
    const nn::VectorF obs = batch.obs.row(i).transpose();  // a contiguous copy of the row
    agent->act(obs.data(), /*deterministic=*/true, action.row(i).data());
  }
  const nn::MatrixF target = agent->compute_critic_target(batch, next_eps);
  sac::PixelUpdateStats stats;
  agent->compute_critic_gradients(batch, stats);
  agent->compute_actor_gradients(batch, eps, stats);
  // The actor pass just ran on these frames: the decoder reuses it, as an update does.
  if (agent->has_decoder()) agent->compute_decoder_gradients(batch, dequantise, true, stats);

  // Row-major matrices in torch's [rows, cols] layout.
  nn::SafeTensors out;
  out.metadata = {{"format", "ntk_sac.pixel_outputs"}, {"checkpoint", a.checkpoint}};
  auto add = [&](const char* name, const nn::MatrixF& m) {
    const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> r = m;
    out.add(name, {r.rows(), r.cols()}, r.data());
  };
  add("obs", batch.obs);
  add("next_obs", batch.next_obs);
  add("action", batch.action);
  add("reward", batch.reward);
  add("not_done", batch.not_done);
  add("next_eps", next_eps);
  add("eps", eps);
  add("dequantise", dequantise);
  add("deterministic_action", action);
  add("critic_target", target);
  const std::pair<const char*, double> scalars[] = {
      {"discount", agent->config().discount},
      {"critic_loss", stats.critic_loss},
      {"mean_q", stats.mean_q},
      {"actor_loss", stats.actor_loss},
      {"alpha_loss", stats.alpha_loss},
      {"entropy", stats.entropy},
      {"reconstruction_loss", stats.reconstruction_loss},
      {"latent_loss", stats.latent_loss}};
  for (const auto& [name, value] : scalars) out.add(name, {}, &value);
  nn::save_safetensors(a.out, out);
  std::printf("wrote %s: %d transitions of %s (critic loss %.6g, actor loss %.6g%s)\n",
              a.out.c_str(), b, a.checkpoint.c_str(), stats.critic_loss, stats.actor_loss,
              agent->has_decoder() ? ", with the decoder's losses" : "");
}

}  // namespace

void add_pixel_commands(CLI::App& app) {
  auto args = std::make_shared<PixelOutputsArgs>();
  auto* cmd = app.add_subcommand(
      "pixel-outputs",
      "What a pixel SAC+AE checkpoint computes on transitions of its replay buffer: the batch, "
      "its noises, deterministic actions, critic targets and the update's losses (safetensors)");
  cmd->add_option("--checkpoint", args->checkpoint, "checkpoint.safetensors of a pixel run")
      ->required();
  cmd->add_option("--out", args->out, "output file (safetensors)")->required();
  cmd->add_option("--n", args->n, "transitions to sample")->check(CLI::Range(1, 4096));
  cmd->add_option("--seed", args->seed, "seed of the sampling and the noises");
  cmd->callback([args] { run(*args); });
}

}  // namespace ntk_sac::cli
