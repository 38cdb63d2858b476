#include "ntk_sac/sac/agent.h"

#include <cmath>
#include <stdexcept>

#include "ntk_sac/sac/metadata.h"

namespace ntk_sac::sac {
namespace {

// FFN's width is 40 features per input.
nn::FourierSpec fourier_spec(nn::FeatureKind kind, int width, double scale, int inputs) {
  nn::FourierSpec f;
  f.kind = kind;
  if (!f.enabled()) return f;
  f.width = width > 0 ? width : 40 * inputs;
  f.scale = scale;
  return f;
}

}  // namespace

ActorSpec make_actor_spec(int obs_dim, int action_dim, const SacConfig& c) {
  ActorSpec s;
  s.obs_dim = obs_dim;
  s.action_dim = action_dim;
  s.hidden = c.hidden;
  s.activation = c.activation;
  s.features =
      fourier_spec(c.actor_features, c.actor_fourier_width, c.actor_fourier_scale, obs_dim);
  s.log_std_min = float(c.log_std_min);
  s.log_std_max = float(c.log_std_max);
  return s;
}

CriticSpec make_critic_spec(int obs_dim, int action_dim, const SacConfig& c) {
  CriticSpec s;
  s.obs_dim = obs_dim;
  s.action_dim = action_dim;
  s.hidden = c.hidden;
  s.activation = c.activation;
  s.features =
      fourier_spec(c.critic_features, c.fourier_width, c.fourier_scale, obs_dim + action_dim);
  return s;
}

namespace {

// Checked before any network is built from it.
SacConfig validated(const SacConfig& c) {
  c.validate();
  return c;
}

// The two critics are independent: run them on one core each when asked and there are threads
// for it (OpenBLAS's OpenMP build runs single-threaded inside a parallel region).
template <typename F1, typename F2>
void run_pair(bool parallel, F1&& f1, F2&& f2) {
  if (!parallel || nn::num_threads() < 2) {
    f1();
    f2();
    return;
  }
#pragma omp parallel sections num_threads(2)
  {
#pragma omp section
    f1();
#pragma omp section
    f2();
  }
}

}  // namespace

SacAgent::SacAgent(int obs_dim, int action_dim, const SacConfig& config, std::uint64_t seed,
                   int episode_length)
    : obs_dim_(obs_dim),
      action_dim_(action_dim),
      config_(validated(config)),
      target_entropy_(std::isnan(config.target_entropy) ? -double(action_dim)
                                                        : config.target_entropy),
      parallel_critics_(config.parallel_critics),
      critic_(make_critic_spec(obs_dim, action_dim, config)),
      critic_target_(critic_),
      actor_(make_actor_spec(obs_dim, action_dim, config)),
      log_alpha_(nn::VectorF::Constant(1, float(std::log(config.init_temperature)))),
      log_alpha_grad_(nn::VectorF::Zero(1)),
      critic_opt_(critic_.num_parameters(), config.critic_lr, config.critic_beta1,
                  config.critic_beta2),
      actor_opt_(actor_.trunk().num_parameters(), config.actor_lr, config.actor_beta1,
                 config.actor_beta2),
      alpha_opt_(1, config.alpha_lr, config.alpha_beta1, config.alpha_beta2),
      replay_(obs_dim, action_dim, config.replay_capacity, episode_length),
      policy_rng_(derive_seed(seed, 1)),
      replay_rng_(derive_seed(seed, 2)),
      explore_rng_(derive_seed(seed, 3)) {
  Rng init_rng(network_init_seed(seed));
  critic_.initialize(init_rng);
  actor_.initialize(init_rng);
  critic_target_.parameters() = critic_.parameters();  // pytorch_sac: load_state_dict
  const int b = config.batch_size, o = obs_dim, a = action_dim;
  batch_.resize(b, o, a);
  next_eps_.resize(b, a);
  eps_.resize(b, a);
  sa_.resize(b, o + a);
  next_sa_.resize(b, o + a);
  actor_sa_.resize(b, o + a);
  target_q_.resize(b, 1);
  dq1_.resize(b, 1);
  dq2_.resize(b, 1);
  grad_action_.resize(b, a);
  grad_action2_.resize(b, a);
  rows1_.reserve(std::size_t(b));
  rows2_.reserve(std::size_t(b));
  grad_log_prob_.resize(b);
}

CriticSpec SacAgent::critic_spec() const { return critic_.spec(); }

void SacAgent::act(const float* obs, bool deterministic, float* action) {
  actor_.act(obs, deterministic, policy_rng_, action);
}

void SacAgent::explore(const float* obs, std::int64_t step, float* action) {
  if (step < config_.num_seed_steps) {
    for (int i = 0; i < action_dim_; ++i) action[i] = float(2 * uniform01(explore_rng_) - 1);
    return;
  }
  act(obs, false, action);
}

void SacAgent::observe(const float* obs, const float* action, float reward, const float* next_obs,
                       bool terminal) {
  replay_.add(obs, action, reward, next_obs, terminal ? 0.f : 1.f);
}

bool SacAgent::update(std::int64_t step, UpdateStats* stats) {
  if (step < config_.num_seed_steps || replay_.size() == 0) return false;
  replay_.sample(batch_, replay_rng_);
  fill_normal(next_eps_.data(), std::size_t(next_eps_.size()), policy_rng_);
  fill_normal(eps_.data(), std::size_t(eps_.size()), policy_rng_);
  UpdateStats local;
  update_on(batch_, next_eps_, eps_, step, stats ? *stats : local);
  return true;
}

void SacAgent::update_on(const Batch& batch, const nn::MatrixF& next_eps, const nn::MatrixF& eps,
                         std::int64_t step, UpdateStats& stats) {
  compute_critic_gradients(batch, next_eps, stats);
  critic_opt_.step(critic_.parameters(), nn::ConstVectorMap<float>(critic_.gradients().data(),
                                                                   critic_.gradients().size()));
  stats.actor_updated = step % config_.actor_update_frequency == 0;
  if (stats.actor_updated) {
    compute_actor_gradients(batch, eps, stats);
    actor_opt_.step(actor_.trunk().parameters(),
                    nn::ConstVectorMap<float>(actor_.trunk().gradients().data(),
                                              actor_.trunk().gradients().size()));
    if (config_.learnable_temperature) {
      log_alpha_grad_[0] = float(stats.alpha_grad);
      alpha_opt_.step(nn::VectorMap<float>(log_alpha_.data(), 1),
                      nn::ConstVectorMap<float>(log_alpha_grad_.data(), 1));
    }
  }
  stats.target_updated = step % config_.critic_target_update_frequency == 0;
  if (stats.target_updated) soft_update_target();
}

void SacAgent::compute_critic_gradients(const Batch& batch, const nn::MatrixF& next_eps,
                                        UpdateStats& stats) {
  const int o = obs_dim_, a = action_dim_;
  const auto b = float(batch.size());
  const float alpha = std::exp(log_alpha_[0]);
  stats.alpha = alpha;
  // Target y = r + not_done_no_max * gamma * (min(Q1', Q2')(s', a') - alpha log pi(a'|s')),
  // a' ~ pi(s'): forward passes only, nothing here is differentiated.
  dist_.sample(actor_.trunk().forward(batch.next_obs), next_eps, float(config_.log_std_min),
               float(config_.log_std_max));
  next_sa_.leftCols(o) = batch.next_obs;
  next_sa_.rightCols(a) = dist_.action;
  const nn::MatrixF *tq1 = nullptr, *tq2 = nullptr;
  run_pair(
      parallel_critics_, [&] { tq1 = &critic_target_.q1().forward(next_sa_); },
      [&] { tq2 = &critic_target_.q2().forward(next_sa_); });
  const auto target_v = tq1->array().min(tq2->array()) - alpha * dist_.log_prob.array();
  target_q_ = batch.reward.array() + batch.not_done.array() * float(config_.discount) * target_v;

  sa_.leftCols(o) = batch.obs;
  sa_.rightCols(a) = batch.action;
  double loss1 = 0, loss2 = 0, mean1 = 0, mean2 = 0;
  // d/dQ of mean((Q - y)^2) = 2 (Q - y) / B.
  auto head = [&](nn::Network<float>& q, nn::MatrixF& dq, double& loss, double& mean) {
    const nn::MatrixF& out = q.forward(sa_);
    dq = out - target_q_;
    loss = double(dq.squaredNorm()) / b;
    mean = double(out.sum()) / b;
    dq *= 2.f / b;
    q.backward(dq, true, false, /*accumulate=*/false);  // each head writes its own gradients
  };
  run_pair(
      parallel_critics_, [&] { head(critic_.q1(), dq1_, loss1, mean1); },
      [&] { head(critic_.q2(), dq2_, loss2, mean2); });
  stats.critic_loss = loss1 + loss2;
  stats.mean_q = 0.5 * (mean1 + mean2);
}

void SacAgent::compute_actor_gradients(const Batch& batch, const nn::MatrixF& eps,
                                       UpdateStats& stats) {
  const int o = obs_dim_, a = action_dim_;
  const auto b = float(batch.size());
  const float alpha = std::exp(log_alpha_[0]);
  stats.alpha = alpha;
  dist_.sample(actor_.trunk().forward(batch.obs), eps, float(config_.log_std_min),
               float(config_.log_std_max));
  actor_sa_.leftCols(o) = batch.obs;
  actor_sa_.rightCols(a) = dist_.action;
  const nn::MatrixF *q1 = nullptr, *q2 = nullptr;
  run_pair(
      parallel_critics_, [&] { q1 = &critic_.q1().forward(actor_sa_); },
      [&] { q2 = &critic_.q2().forward(actor_sa_); });
  // Loss mean(alpha logpi - min(Q1, Q2)); torch.min's gradient goes to the smaller head, split
  // in half on ties. So each sample is backpropagated through one head only (both on a tie),
  // and only for dQ/da: no weight gradients of the critic here.
  const auto q1a = q1->array(), q2a = q2->array();
  stats.actor_loss = double((alpha * dist_.log_prob.array() - q1a.min(q2a)).sum()) / double(b);
  split_min_gradient(*q1, *q2, -1.f / b, rows1_, dq1_, rows2_, dq2_);
  // One matrix per head: a tied sample gets a share from each, possibly at the same time.
  auto head = [&](nn::Network<float>& q, const nn::RowIndices& rows, const nn::MatrixF& dq,
                  nn::MatrixF& grad_action) {
    grad_action.setZero();
    grad_action(nn::rows_of(rows), Eigen::all) = q.input_gradient_of_rows(rows, dq).rightCols(a);
  };
  run_pair(
      parallel_critics_, [&] { head(critic_.q1(), rows1_, dq1_, grad_action_); },
      [&] { head(critic_.q2(), rows2_, dq2_, grad_action2_); });
  grad_action_ += grad_action2_;
  grad_log_prob_.setConstant(alpha / b);
  dist_.backward(grad_action_, grad_log_prob_, grad_actor_out_);
  actor_.trunk().backward(grad_actor_out_, true, false, /*accumulate=*/false);

  // Alpha loss mean(alpha (-logpi - H)) with alpha = exp(log_alpha), logpi detached.
  const double mean_neg_logp = -double(dist_.log_prob.sum()) / double(b);
  stats.entropy = mean_neg_logp;
  stats.alpha_loss = double(alpha) * (mean_neg_logp - target_entropy_);
  stats.alpha_grad = stats.alpha_loss;  // d/dlog_alpha of alpha * c is alpha * c
}

void SacAgent::soft_update_target() {
  nn::soft_update(
      critic_target_.parameters(),
      nn::ConstVectorMap<float>(critic_.parameters().data(), critic_.parameters().size()),
      config_.critic_tau);
}

void SacAgent::set_critic(const DoubleQCritic& critic) {
  if (critic.spec() != critic_.spec())
    throw std::invalid_argument("set_critic: critic is " + critic.spec().describe() +
                                ", the agent's is " + critic_.spec().describe());
  critic_.parameters() = critic.parameters();
  critic_target_.parameters() = critic.parameters();
}

void SacAgent::save(nn::SafeTensors& st, bool with_replay) const {
  for (const auto& [k, v] : critic_metadata(critic_.spec())) st.metadata[k] = v;
  st.metadata["format"] = "ntk_sac.sac_agent";  // the whole agent, not a critic file
  critic_.add_to(st, "critic.");
  critic_target_.add_to(st, "critic_target.");
  actor_.add_to(st, "actor.");
  st.add("log_alpha", {}, log_alpha_.data());  // 0-d, as pytorch_sac's torch.tensor(log(alpha))
  add_adam(st, "critic_optimizer", critic_opt_);
  add_adam(st, "actor_optimizer", actor_opt_);
  add_adam(st, "log_alpha_optimizer", alpha_opt_);
  st.metadata["rng.policy"] = rng_state(policy_rng_);
  st.metadata["rng.replay"] = rng_state(replay_rng_);
  st.metadata["rng.explore"] = rng_state(explore_rng_);
  if (with_replay) replay_.save(st, "replay.");
}

void SacAgent::load(const nn::SafeTensors& st, bool with_replay) {
  const CriticSpec found = critic_spec_from_metadata(st);
  if (found != critic_.spec())
    throw nn::CheckpointError(st.source + ": agent networks are " + found.describe() +
                              "; this run needs " + critic_.spec().describe());
  critic_.read_from(st, "critic.");
  critic_target_.read_from(st, "critic_target.");
  actor_.read_from(st, "actor.");
  // Checkpoints written before log_alpha was 0-d hold it with shape [1].
  const auto& tensors = st.tensors();
  const auto it = tensors.find("log_alpha");
  const bool shape_1 = it != tensors.end() && it->second.shape == std::vector<std::int64_t>{1};
  st.read("log_alpha", shape_1 ? std::vector<std::int64_t>{1} : std::vector<std::int64_t>{},
          log_alpha_.data());
  read_adam(st, "critic_optimizer", critic_opt_);
  read_adam(st, "actor_optimizer", actor_opt_);
  read_adam(st, "log_alpha_optimizer", alpha_opt_);
  for (auto [key, rng] :
       {std::pair{"rng.policy", &policy_rng_}, std::pair{"rng.replay", &replay_rng_},
        std::pair{"rng.explore", &explore_rng_}}) {
    try {
      set_rng_state(*rng, st.meta(key));
    } catch (const std::runtime_error&) {
      throw nn::CheckpointError(st.source + ": metadata '" + key +
                                "' is not a random-generator state");
    }
  }
  if (with_replay) replay_.load(st, "replay.");
}

}  // namespace ntk_sac::sac
