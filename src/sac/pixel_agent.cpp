#include "ntk_sac/sac/pixel_agent.h"

#include <cmath>
#include <stdexcept>

#include "ntk_sac/nn/init.h"
#include "ntk_sac/nn/mlp.h"
#include "ntk_sac/sac/metadata.h"

namespace ntk_sac::sac {
namespace {

constexpr float kSquashEpsilon = 1e-6f;  // pytorch_sac_ae's log(relu(1 - pi^2) + 1e-6)

// Images between two convolutions (a ReLU between them) stay in oneDNN's blocked layout.
nn::ActivationLayout interior(const PixelSacConfig& c, bool between_convolutions) {
  return between_convolutions && c.filters % 16 == 0 ? nn::ActivationLayout::kBlocked
                                                     : nn::ActivationLayout::kPyTorch;
}

nn::Network<float> make_convs(const PixelSacConfig& c) {
  nn::Network<float> net;
  nn::ImageShape shape = c.observation();
  const std::size_t n = c.strides.size();
  for (std::size_t i = 0; i < n; ++i) {
    auto conv = std::make_unique<nn::Conv2d<float>>(shape, c.filters, 3, c.strides[i]);
    conv->set_layouts(interior(c, i > 0), interior(c, i + 1 < n));
    shape = conv->output_shape();
    const std::string name = "convs." + std::to_string(i);
    net.add(std::move(conv), name);
    net.add(std::make_unique<nn::ReLU<float>>(shape.size()), name + ".relu");
  }
  return net;
}

nn::ImageShape conv_output(const PixelSacConfig& c) {
  nn::ImageShape shape = c.observation();
  for (int s : c.strides)
    shape = {c.filters, (shape.height - 3) / s + 1, (shape.width - 3) / s + 1};
  return shape;
}

// fc, LayerNorm, tanh: the encoder after its convolutions.
nn::Network<float> make_head(const PixelSacConfig& c) {
  nn::Network<float> net;
  net.add(std::make_unique<nn::Linear<float>>(conv_output(c).size(), c.feature_dim), "fc");
  net.add(std::make_unique<nn::LayerNorm<float>>(c.feature_dim), "ln");
  net.add(std::make_unique<nn::Tanh<float>>(c.feature_dim), "tanh");
  return net;
}

nn::Network<float> make_trunk(const PixelSacConfig& c, int input, int output) {
  nn::MlpSpec spec;
  spec.input_dim = input;
  spec.hidden = c.hidden;
  spec.output_dim = output;
  return nn::make_mlp<float>(spec);
}

// pytorch_sac_ae's PixelDecoder: fc + ReLU to the conv output, stride-1 transposed convs + ReLU
// undoing the encoder's stride-1 convs, then one undoing its first conv (no activation).
nn::Network<float> make_decoder(const PixelSacConfig& c) {
  nn::Network<float> net;
  nn::ImageShape shape = conv_output(c);
  net.add(std::make_unique<nn::Linear<float>>(c.feature_dim, shape.size()), "fc");
  net.add(std::make_unique<nn::ReLU<float>>(shape.size()), "fc.relu");
  const int n = int(c.strides.size());
  for (int i = 0; i < n; ++i) {
    const int stride = c.strides[std::size_t(n - 1 - i)];
    const bool last = i == n - 1;
    // The size before the convolution this undoes: output padding restores what its floor lost.
    const int before = last ? c.image_size : shape.height + 2;  // stride-1 layers add 2
    const int padding = before - ((shape.height - 1) * stride + 3);
    auto deconv = std::make_unique<nn::ConvTranspose2d<float>>(
        shape, last ? c.observation().channels : c.filters, 3, stride, padding);
    deconv->set_layouts(interior(c, i > 0), interior(c, !last));
    shape = deconv->output_shape();
    const std::string name = "deconvs." + std::to_string(i);
    net.add(std::move(deconv), name);
    if (!last) net.add(std::make_unique<nn::ReLU<float>>(shape.size()), name + ".relu");
  }
  return net;
}

// pytorch_sac_ae's weight_init: Linear orthogonal with zero bias; Conv2d and ConvTranspose2d
// "delta-orthogonal", zero but for an orthogonal kernel centre of ReLU gain sqrt(2).
void weight_init(nn::Network<float>& net, Rng& rng) {
  net.initialize(nn::Init::kOrthogonal, rng);
  auto params = net.parameters();
  for (const auto& p : net.named_parameters()) {
    if (p.shape.size() != 4) continue;
    const int d0 = int(p.shape[0]), d1 = int(p.shape[1]), k = int(p.shape[2]);
    nn::MatrixF centre(d0, d1);
    nn::orthogonal_(nn::MatrixMap<float>(centre.data(), d0, d1), rng);
    float* w = params.data() + p.offset;
    std::fill(w, w + p.size, 0.f);
    const int mid = k / 2;
    for (int i = 0; i < d0; ++i)
      for (int j = 0; j < d1; ++j)
        w[((i * d1 + j) * k + mid) * k + mid] = float(std::sqrt(2.0)) * centre(i, j);
  }
}

// Binds a copy of `net`'s layout to `params` (shared values) with its own gradient space.
void tie(nn::Network<float>& copy, nn::Network<float>& source, nn::VectorF& grads) {
  copy.parameters() = source.parameters();
  grads.resize(Eigen::Index(source.num_parameters()));
  copy.bind(source.parameters().data(), grads.data());
}

nn::ConstVectorMap<float> as_const(nn::VectorMap<float> v) {
  return nn::ConstVectorMap<float>(v.data(), v.size());
}

void add_net(nn::SafeTensors& st, const nn::Network<float>& net, const std::string& prefix) {
  const auto params = net.parameters();
  for (const auto& p : net.named_parameters(prefix))
    st.add(p.name, p.shape, params.data() + p.offset);
}

void read_net(const nn::SafeTensors& st, nn::Network<float>& net, const std::string& prefix) {
  auto params = net.parameters();
  for (const auto& p : net.named_parameters(prefix))
    st.read(p.name, p.shape, params.data() + p.offset);
}

const PixelSacConfig& validated(const PixelSacConfig& c) {
  c.validate();
  return c;
}

}  // namespace

void PixelSacConfig::validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("pixel SAC: " + what); };
  if (frame_stack < 1) fail("frame_stack must be >= 1, got " + std::to_string(frame_stack));
  if (filters < 1 || feature_dim < 1) fail("filters and feature_dim must be >= 1");
  if (strides.empty()) fail("the encoder needs at least one convolution");
  int size = image_size;
  for (std::size_t i = 0; i < strides.size(); ++i) {
    if (strides[i] < 1 || (i > 0 && strides[i] != 1))
      fail("encoder strides must be >= 1 and all but the first 1 (the decoder mirrors them)");
    if (size < 3)
      fail("image_size " + std::to_string(image_size) + " is too small for " +
           std::to_string(strides.size()) + " 3x3 convolutions");
    size = (size - 3) / strides[i] + 1;
  }
  if (hidden.empty()) fail("hidden needs at least one width");
  if (batch_size < 1) fail("batch_size must be >= 1");
  if (actor_update_frequency < 1 || critic_target_update_frequency < 1 ||
      decoder_update_frequency < 1)
    fail("update frequencies must be >= 1");
  if (!(critic_tau > 0 && critic_tau <= 1) || !(encoder_tau > 0 && encoder_tau <= 1))
    fail("critic_tau and encoder_tau must lie in (0, 1]");
  if (!(log_std_min < log_std_max)) fail("log_std_min must be below log_std_max");
  if (init_temperature <= 0) fail("init_temperature must be > 0");
  if (replay_capacity <= frame_stack) fail("replay_capacity must exceed frame_stack");
  if (init_steps < 0) fail("init_steps must be >= 0");
}

PixelSacAgent::PixelSacAgent(int action_dim, const PixelSacConfig& config, std::uint64_t seed)
    : action_dim_(action_dim),
      config_(validated(config)),
      critic_convs_(make_convs(config)),
      critic_head_(make_head(config)),
      q1_(make_trunk(config, config.feature_dim + action_dim, 1)),
      q2_(q1_),
      target_convs_(critic_convs_),
      target_head_(critic_head_),
      target_q1_(q1_),
      target_q2_(q1_),
      actor_convs_(critic_convs_),
      actor_head_(critic_head_),
      actor_trunk_(make_trunk(config, config.feature_dim, 2 * action_dim)),
      act_convs_(critic_convs_),
      act_head_(critic_head_),
      act_trunk_(actor_trunk_),
      decoder_(config.decoder ? make_decoder(config) : nn::Network<float>()),
      critic_group_({&critic_convs_, &critic_head_, &q1_, &q2_}),
      target_group_({&target_convs_, &target_head_, &target_q1_, &target_q2_}),
      actor_group_({&actor_head_, &actor_trunk_}),
      encoder_size_(critic_convs_.num_parameters() + critic_head_.num_parameters()),
      log_alpha_(nn::VectorF::Constant(1, float(std::log(config.init_temperature)))),
      log_alpha_grad_(nn::VectorF::Zero(1)),
      critic_opt_(critic_group_.size(), config.critic_lr, config.critic_beta1),
      actor_opt_(actor_group_.size(), config.actor_lr, config.actor_beta1),
      alpha_opt_(1, config.alpha_lr, config.alpha_beta1),
      encoder_opt_(encoder_size_, config.encoder_lr),
      decoder_opt_(decoder_.num_parameters(), config.decoder_lr),
      replay_(config.frame(), config.frame_stack, action_dim, config.replay_capacity),
      policy_rng_(derive_seed(seed, 1)),
      replay_rng_(derive_seed(seed, 2)),
      explore_rng_(derive_seed(seed, 3)) {
  if (action_dim < 1) throw std::invalid_argument("pixel SAC: action_dim must be >= 1");
  Rng init_rng(network_init_seed(seed));
  for (auto* net : {&critic_convs_, &critic_head_, &q1_, &q2_, &actor_head_, &actor_trunk_})
    weight_init(*net, init_rng);
  if (config.decoder) weight_init(decoder_, init_rng);
  target_group_.parameters() = critic_group_.parameters();  // critic_target.load_state_dict
  tie(actor_convs_, critic_convs_, actor_conv_grads_);      // actor.encoder.copy_conv_weights_from
  tie(act_convs_, critic_convs_, act_grads_[0]);
  tie(act_head_, actor_head_, act_grads_[1]);
  tie(act_trunk_, actor_trunk_, act_grads_[2]);
  dist_.squash_epsilon = act_dist_.squash_epsilon = kSquashEpsilon;

  const int b = config.batch_size, o = observation_size(), a = action_dim, f = config.feature_dim;
  batch_.resize(b, o, a);
  next_eps_.resize(b, a);
  eps_.resize(b, a);
  if (config.decoder) {
    dequantise_.resize(b, o);
    rec_grad_.resize(b, o);
  }
  sa_.resize(b, f + a);
  target_q_.resize(b, 1);
  dq1_.resize(b, 1);
  dq2_.resize(b, 1);
  grad_action_.resize(b, a);
  grad_action2_.resize(b, a);
  grad_h_.resize(b, f);
  rows1_.reserve(std::size_t(b));
  rows2_.reserve(std::size_t(b));
  grad_log_prob_.resize(b);
  act_obs_.resize(1, o);
  act_eps_.resize(1, a);
}

void PixelSacAgent::act(const float* obs, bool deterministic, float* action) {
  act_obs_ = nn::ConstMatrixMap<float>(obs, 1, observation_size());
  const nn::MatrixF& out = act_trunk_.infer(act_head_.infer(act_convs_.infer(act_obs_)));
  if (deterministic) {
    for (int i = 0; i < action_dim_; ++i) action[i] = std::tanh(out(0, i));
    return;
  }
  fill_normal(act_eps_.data(), std::size_t(action_dim_), policy_rng_);
  act_dist_.sample(out, act_eps_, float(config_.log_std_min), float(config_.log_std_max));
  for (int i = 0; i < action_dim_; ++i) action[i] = act_dist_.action(0, i);
}

void PixelSacAgent::explore(const float* obs, std::int64_t step, float* action) {
  if (step < config_.init_steps) {
    for (int i = 0; i < action_dim_; ++i) action[i] = float(2 * uniform01(explore_rng_) - 1);
    return;
  }
  act(obs, false, action);
}

bool PixelSacAgent::update(std::int64_t step, PixelUpdateStats* stats) {
  if (step < config_.init_steps || replay_.size() == 0) return false;
  replay_.sample(batch_, replay_rng_);
  fill_normal(next_eps_.data(), std::size_t(next_eps_.size()), policy_rng_);
  fill_normal(eps_.data(), std::size_t(eps_.size()), policy_rng_);
  if (config_.decoder)
    for (Eigen::Index i = 0; i < dequantise_.size(); ++i)
      dequantise_.data()[i] = float(uniform01(policy_rng_));
  PixelUpdateStats local;
  update_on(batch_, next_eps_, eps_, dequantise_, step, stats ? *stats : local);
  return true;
}

void PixelSacAgent::update_on(const Batch& batch, const nn::MatrixF& next_eps,
                              const nn::MatrixF& eps, const nn::MatrixF& dequantise,
                              std::int64_t step, PixelUpdateStats& stats) {
  compute_critic_target(batch, next_eps);
  compute_critic_gradients(batch, stats);
  critic_opt_.step(critic_group_.parameters(), as_const(critic_group_.gradients()));
  stats.actor_updated = step % config_.actor_update_frequency == 0;
  if (stats.actor_updated) {
    compute_actor_gradients(batch, eps, stats);
    actor_opt_.step(actor_group_.parameters(), as_const(actor_group_.gradients()));
    log_alpha_grad_[0] = float(stats.alpha_grad);
    alpha_opt_.step(nn::VectorMap<float>(log_alpha_.data(), 1),
                    nn::ConstVectorMap<float>(log_alpha_grad_.data(), 1));
  }
  stats.target_updated = step % config_.critic_target_update_frequency == 0;
  if (stats.target_updated) soft_update_target();
  stats.decoder_updated = config_.decoder && step % config_.decoder_update_frequency == 0;
  if (stats.decoder_updated) {
    compute_decoder_gradients(batch, dequantise, /*features_ready=*/stats.actor_updated, stats);
    const auto n = Eigen::Index(encoder_size_);
    encoder_opt_.step(nn::VectorMap<float>(critic_group_.parameters().data(), n),
                      nn::ConstVectorMap<float>(critic_group_.gradients().data(), n));
    // torch.optim.Adam's weight_decay: g + wd * theta enters the moments.
    decoder_.gradients() += float(config_.decoder_weight_decay) * decoder_.parameters();
    decoder_opt_.step(decoder_.parameters(), as_const(decoder_.gradients()));
  }
}

const nn::MatrixF& PixelSacAgent::compute_critic_target(const Batch& batch,
                                                        const nn::MatrixF& next_eps) {
  const int f = config_.feature_dim, a = action_dim_;
  const float alpha = std::exp(log_alpha_[0]);
  // y = r + not_done gamma (min(Q1', Q2')(s', a') - alpha log pi(a'|s')), a' ~ pi(s'); nothing
  // is backpropagated through these passes, so they keep no activations.
  const nn::MatrixF& features = actor_head_.infer(actor_convs_.infer(batch.next_obs));
  dist_.sample(actor_trunk_.infer(features), next_eps, float(config_.log_std_min),
               float(config_.log_std_max));
  sa_.leftCols(f) = target_head_.infer(target_convs_.infer(batch.next_obs));
  sa_.rightCols(a) = dist_.action;
  const nn::MatrixF& tq1 = target_q1_.infer(sa_);
  const nn::MatrixF& tq2 = target_q2_.infer(sa_);
  target_q_ =
      batch.reward.array() + batch.not_done.array() * float(config_.discount) *
                                 (tq1.array().min(tq2.array()) - alpha * dist_.log_prob.array());
  return target_q_;
}

void PixelSacAgent::compute_critic_gradients(const Batch& batch, UpdateStats& stats) {
  const int f = config_.feature_dim, a = action_dim_;
  const auto b = float(batch.size());
  stats.alpha = std::exp(double(log_alpha_[0]));
  sa_.leftCols(f) = critic_head_.forward(critic_convs_.forward(batch.obs));
  sa_.rightCols(a) = batch.action;
  double loss = 0, mean = 0;
  for (auto [q, dq] : {std::pair{&q1_, &dq1_}, std::pair{&q2_, &dq2_}}) {
    const nn::MatrixF& out = q->forward(sa_);
    *dq = out - target_q_;  // d/dQ of mean((Q - y)^2) = 2 (Q - y) / B
    loss += double(dq->squaredNorm()) / b;
    mean += 0.5 * double(out.sum()) / b;
    *dq *= 2.f / b;
    q->backward(*dq, true, true, /*accumulate=*/false);
  }
  grad_h_ = q1_.input_gradient().leftCols(f) + q2_.input_gradient().leftCols(f);
  critic_head_.backward(grad_h_, true, true, false);
  critic_convs_.backward(critic_head_.input_gradient(), true, false, false);
  stats.critic_loss = loss;
  stats.mean_q = mean;
}

void PixelSacAgent::compute_actor_gradients(const Batch& batch, const nn::MatrixF& eps,
                                            UpdateStats& stats) {
  const int f = config_.feature_dim, a = action_dim_;
  const auto b = float(batch.size());
  const float alpha = std::exp(log_alpha_[0]);
  stats.alpha = alpha;
  // Both encoders detached after the convolutions, which are one set of weights: one pass, through
  // the critic's, whose activations and features the decoder step then reuses (an actor step
  // moves neither the convolutions nor the critic's fc and LayerNorm).
  const nn::MatrixF& conv = critic_convs_.forward(batch.obs);
  dist_.sample(actor_trunk_.forward(actor_head_.forward(conv)), eps, float(config_.log_std_min),
               float(config_.log_std_max));
  sa_.leftCols(f) = critic_head_.forward(conv);
  sa_.rightCols(a) = dist_.action;
  const nn::MatrixF& q1 = q1_.forward(sa_);
  const nn::MatrixF& q2 = q2_.forward(sa_);
  stats.actor_loss =
      double((alpha * dist_.log_prob.array() - q1.array().min(q2.array())).sum()) / double(b);
  // torch.min's gradient goes to the smaller head (half each on a tie): dQ/da through it only.
  split_min_gradient(q1, q2, -1.f / b, rows1_, dq1_, rows2_, dq2_);
  grad_action_.setZero();
  grad_action2_.setZero();
  grad_action_(nn::rows_of(rows1_), Eigen::all) =
      q1_.input_gradient_of_rows(rows1_, dq1_).rightCols(a);
  grad_action2_(nn::rows_of(rows2_), Eigen::all) =
      q2_.input_gradient_of_rows(rows2_, dq2_).rightCols(a);
  grad_action_ += grad_action2_;
  grad_log_prob_.setConstant(alpha / b);
  dist_.backward(grad_action_, grad_log_prob_, grad_actor_out_);
  actor_trunk_.backward(grad_actor_out_, true, true, false);
  actor_head_.backward(actor_trunk_.input_gradient(), true, false, false);

  // Alpha loss mean(alpha (-logpi - H)) with logpi detached; d/dlog_alpha = the loss.
  const double mean_neg_logp = -double(dist_.log_prob.sum()) / double(b);
  stats.entropy = mean_neg_logp;
  stats.alpha_loss = double(alpha) * (mean_neg_logp - target_entropy());
  stats.alpha_grad = stats.alpha_loss;
}

void PixelSacAgent::compute_decoder_gradients(const Batch& batch, const nn::MatrixF& dequantise,
                                              bool features_ready, PixelUpdateStats& stats) {
  if (!config_.decoder) throw std::logic_error("pixel SAC: no decoder (decoder none)");
  const auto b = float(batch.size());
  const nn::MatrixF& h = features_ready ? critic_head_.output()
                                        : critic_head_.forward(critic_convs_.forward(batch.obs));
  const nn::MatrixF& rec = decoder_.forward(h);
  const auto n = float(rec.size());
  // Target: pytorch_sac_ae's preprocess_obs, 5 bits: floor(x / 8) / 32 + U(0, 1/32) - 0.5 of the
  // 8-bit pixels x (stored exactly: obs = x / 255).
  rec_grad_ = rec.array() - (((batch.obs.array() * 255.f).round() / 8.f).floor() / 32.f +
                             dequantise.array() / 32.f - 0.5f);
  stats.reconstruction_loss = double(rec_grad_.squaredNorm()) / double(n);
  stats.latent_loss = 0.5 * double(h.squaredNorm()) / double(b);
  rec_grad_ *= 2.f / n;
  decoder_.backward(rec_grad_, true, true, false);
  const float lambda = float(config_.decoder_latent_lambda);
  grad_h_ = decoder_.input_gradient() + (lambda / b) * h;
  critic_head_.backward(grad_h_, true, true, false);
  critic_convs_.backward(critic_head_.input_gradient(), true, false, false);
}

void PixelSacAgent::soft_update_target() {
  const auto e = Eigen::Index(encoder_size_), total = Eigen::Index(critic_group_.size());
  float* target = target_group_.parameters().data();
  const float* source = critic_group_.parameters().data();
  nn::soft_update(nn::VectorMap<float>(target + e, total - e),
                  nn::ConstVectorMap<float>(source + e, total - e), config_.critic_tau);
  nn::soft_update(nn::VectorMap<float>(target, e), nn::ConstVectorMap<float>(source, e),
                  config_.encoder_tau);
}

std::map<std::string, std::string> PixelSacAgent::metadata() const {
  return {{"format", "ntk_sac.pixel_sac_agent"},
          {"action_dim", std::to_string(action_dim_)},
          {"image_size", std::to_string(config_.image_size)},
          {"frame_stack", std::to_string(config_.frame_stack)},
          {"filters", std::to_string(config_.filters)},
          {"strides", nn::format_widths(config_.strides)},
          {"feature_dim", std::to_string(config_.feature_dim)},
          {"hidden", nn::format_widths(config_.hidden)},
          {"decoder", config_.decoder ? "pixel" : "none"}};
}

void PixelSacAgent::save(nn::SafeTensors& st) const {
  for (const auto& [k, v] : metadata()) st.metadata[k] = v;
  for (const char* prefix : {"critic.", "critic_target."}) {
    const bool target = prefix[6] == '_';
    add_net(st, target ? target_convs_ : critic_convs_, std::string(prefix) + "encoder.");
    add_net(st, target ? target_head_ : critic_head_, std::string(prefix) + "encoder.");
    add_net(st, target ? target_q1_ : q1_, std::string(prefix) + "Q1.trunk.");
    add_net(st, target ? target_q2_ : q2_, std::string(prefix) + "Q2.trunk.");
  }
  add_net(st, actor_convs_, "actor.encoder.");
  add_net(st, actor_head_, "actor.encoder.");
  add_net(st, actor_trunk_, "actor.trunk.");
  if (config_.decoder) add_net(st, decoder_, "decoder.");
  st.add("log_alpha", {}, log_alpha_.data());
  add_adam(st, "critic_optimizer", critic_opt_);
  add_adam(st, "actor_optimizer", actor_opt_);
  add_adam(st, "log_alpha_optimizer", alpha_opt_);
  if (config_.decoder) {
    add_adam(st, "encoder_optimizer", encoder_opt_);
    add_adam(st, "decoder_optimizer", decoder_opt_);
  }
  st.metadata["rng.policy"] = rng_state(policy_rng_);
  st.metadata["rng.replay"] = rng_state(replay_rng_);
  st.metadata["rng.explore"] = rng_state(explore_rng_);
}

void PixelSacAgent::load(const nn::SafeTensors& st) {
  const auto format = st.metadata.find("format");
  if (format == st.metadata.end() || format->second != "ntk_sac.pixel_sac_agent") {
    const auto obs = st.metadata.find("obs_dim");
    throw nn::CheckpointError(
        st.source + ": not a pixel SAC agent (format '" +
        (format == st.metadata.end() ? std::string() : format->second) + "'" +
        (obs == st.metadata.end() ? "" : ", a state critic of obs_dim " + obs->second) +
        "); a pixel agent needs a checkpoint of one");
  }
  for (const auto& [key, value] : metadata()) {
    const auto found = st.metadata.find(key);
    if (found == st.metadata.end())
      throw nn::CheckpointError(st.source + ": metadata '" + key + "' is missing");
    if (found->second != value)
      throw nn::CheckpointError(st.source + ": " + key + " is " + found->second +
                                " in the checkpoint, this agent has " + value);
  }
  read_net(st, critic_convs_, "critic.encoder.");
  read_net(st, critic_head_, "critic.encoder.");
  read_net(st, q1_, "critic.Q1.trunk.");
  read_net(st, q2_, "critic.Q2.trunk.");
  read_net(st, target_convs_, "critic_target.encoder.");
  read_net(st, target_head_, "critic_target.encoder.");
  read_net(st, target_q1_, "critic_target.Q1.trunk.");
  read_net(st, target_q2_, "critic_target.Q2.trunk.");
  // actor.encoder.convs.* are the critic's (tied): read into the shared buffer once, above.
  read_net(st, actor_head_, "actor.encoder.");
  read_net(st, actor_trunk_, "actor.trunk.");
  if (config_.decoder) read_net(st, decoder_, "decoder.");
  st.read("log_alpha", {}, log_alpha_.data());
  read_adam(st, "critic_optimizer", critic_opt_);
  read_adam(st, "actor_optimizer", actor_opt_);
  read_adam(st, "log_alpha_optimizer", alpha_opt_);
  if (config_.decoder) {
    read_adam(st, "encoder_optimizer", encoder_opt_);
    read_adam(st, "decoder_optimizer", decoder_opt_);
  }
  set_rng_state(policy_rng_, st.meta("rng.policy"));
  set_rng_state(replay_rng_, st.meta("rng.replay"));
  set_rng_state(explore_rng_, st.meta("rng.explore"));
}

// ---- The critic alone ------------------------------------------------------------------------

std::map<std::string, std::string> PixelSacAgent::pixel_critic_metadata() const {
  auto m = metadata();
  m.erase("decoder");
  m["format"] = "ntk_sac.pixel_critic";
  return m;
}

void PixelSacAgent::save_critic(nn::SafeTensors& st) const {
  for (const auto& [k, v] : pixel_critic_metadata()) st.metadata[k] = v;
  add_net(st, critic_convs_, "encoder.");
  add_net(st, critic_head_, "encoder.");
  add_net(st, q1_, "Q1.trunk.");
  add_net(st, q2_, "Q2.trunk.");
}

void PixelSacAgent::load_critic(const nn::SafeTensors& st) {
  const auto format = st.metadata.find("format");
  if (format == st.metadata.end() || format->second != "ntk_sac.pixel_critic") {
    const auto obs = st.metadata.find("obs_dim");
    throw nn::CheckpointError(
        st.source + ": not a pixel critic (format '" +
        (format == st.metadata.end() ? std::string() : format->second) + "'" +
        (obs == st.metadata.end() ? "" : ", a state critic of obs_dim " + obs->second) +
        "); a pixel agent starts from a critic pretrained on a pixel bag");
  }
  for (const auto& [key, value] : pixel_critic_metadata()) {
    const auto found = st.metadata.find(key);
    if (found == st.metadata.end())
      throw nn::CheckpointError(st.source + ": metadata '" + key + "' is missing");
    if (found->second != value)
      throw nn::CheckpointError(st.source + ": " + key + " is " + found->second +
                                " in the critic file, this agent has " + value);
  }
  read_net(st, critic_convs_, "encoder.");
  read_net(st, critic_head_, "encoder.");
  read_net(st, q1_, "Q1.trunk.");
  read_net(st, q2_, "Q2.trunk.");
  target_group_.parameters() = critic_group_.parameters();
}

}  // namespace ntk_sac::sac
