#include "ntk_sac/pretrain/experience.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <stdexcept>
#include <tuple>

#include "ntk_sac/pretrain/pixel_experience.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::pretrain {

Experience make_experience(const std::vector<Transition>& transitions, std::int64_t* mismatched) {
  Experience e;
  if (mismatched) *mismatched = 0;
  if (transitions.empty()) return e;
  e.task = transitions.front().task;
  e.obs_dim = static_cast<int>(transitions.front().observation.size());
  e.action_dim = static_cast<int>(transitions.front().action.size());
  const auto n = static_cast<Eigen::Index>(transitions.size());
  e.state_action.resize(n, e.input_dim());
  // (source, episode, step) -> row; a map keeps it independent of the reading order.
  std::map<std::tuple<std::uint32_t, std::uint32_t, std::uint32_t>, std::int64_t> where;
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& t = transitions[std::size_t(i)];
    if (t.task != e.task)
      throw std::invalid_argument("transition " + std::to_string(i) + " is of task '" + t.task +
                                  "', the first is of '" + e.task + "'");
    if (int(t.observation.size()) != e.obs_dim || int(t.next_observation.size()) != e.obs_dim ||
        int(t.action.size()) != e.action_dim)
      throw std::invalid_argument("transition " + std::to_string(i) + " has dimensions obs " +
                                  std::to_string(t.observation.size()) + ", next obs " +
                                  std::to_string(t.next_observation.size()) + ", action " +
                                  std::to_string(t.action.size()) + "; the first has obs " +
                                  std::to_string(e.obs_dim) + ", action " +
                                  std::to_string(e.action_dim));
    for (int j = 0; j < e.obs_dim; ++j) e.state_action(i, j) = t.observation[std::size_t(j)];
    for (int j = 0; j < e.action_dim; ++j)
      e.state_action(i, e.obs_dim + j) = t.action[std::size_t(j)];
    where[{t.source, t.episode, t.step}] = i;
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& t = transitions[std::size_t(i)];
    if (t.terminal) continue;  // no s' action exists after a terminal state
    auto it = where.find({t.source, t.episode, t.step + 1});
    if (it == where.end()) continue;
    const auto& next = transitions[std::size_t(it->second)];
    if (mismatched && next.observation != t.next_observation) ++*mismatched;
    e.pairs.emplace_back(i, it->second);
  }
  return e;
}

std::vector<Transition> unique_steps(const std::vector<Transition>& transitions, StepAudit* audit) {
  StepAudit a;
  std::vector<Transition> out;
  out.reserve(transitions.size());
  // (source, episode) -> steps received.
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<bool>> seen;
  for (const Transition& t : transitions) {
    std::vector<bool>& steps = seen[{t.source, t.episode}];
    if (t.step >= steps.size()) steps.resize(std::size_t(t.step) + 1, false);
    if (steps[t.step]) {
      ++a.duplicates;
      continue;
    }
    steps[t.step] = true;
    out.push_back(t);
  }
  a.episodes = static_cast<std::int64_t>(seen.size());
  for (const auto& [key, steps] : seen) {
    for (std::size_t k = 0; k < steps.size(); ++k) {
      if (steps[k]) continue;
      std::size_t end = k;
      while (end + 1 < steps.size() && !steps[end + 1]) ++end;
      a.missing += static_cast<std::int64_t>(end - k + 1);
      if (a.first_gap.empty())
        a.first_gap = "episode " + std::to_string(key.second) +
                      (end == k ? " step " + std::to_string(k)
                                : " steps " + std::to_string(k) + "-" + std::to_string(end));
      k = end;
    }
  }
  if (audit) *audit = a;
  return out;
}

std::string describe_probe(const Experience& experience, int n, std::int64_t seed) {
  const std::int64_t m = std::min<std::int64_t>(std::max(n, 0), experience.num_transitions());
  const std::string of =
      std::to_string(m) + " of " + std::to_string(experience.num_transitions()) + " transitions";
  return seed >= 0 ? "random " + of + " (seed " + std::to_string(seed) + ")" : "first " + of;
}

std::vector<std::int64_t> probe_indices(const Experience& experience, int n, std::int64_t seed) {
  const std::int64_t total = experience.num_transitions();
  const std::int64_t m = std::min<std::int64_t>(std::max(n, 0), total);
  std::vector<std::int64_t> idx(static_cast<std::size_t>(total));
  std::iota(idx.begin(), idx.end(), 0);
  if (seed >= 0) {
    std::mt19937_64 rng(static_cast<std::uint64_t>(seed));
    for (std::int64_t i = 0; i < m; ++i) {  // partial Fisher-Yates: the first m of a shuffle
      std::uniform_int_distribution<std::int64_t> pick(i, total - 1);
      std::swap(idx[std::size_t(i)], idx[std::size_t(pick(rng))]);
    }
  }
  idx.resize(static_cast<std::size_t>(m));
  return idx;
}

template <typename T>
nn::Matrix<T> gather_rows(const nn::MatrixF& rows, const std::vector<std::int64_t>& indices) {
  nn::Matrix<T> out(static_cast<Eigen::Index>(indices.size()), rows.cols());
  for (std::size_t i = 0; i < indices.size(); ++i)
    out.row(Eigen::Index(i)) = rows.row(indices[i]).template cast<T>();
  return out;
}

template nn::Matrix<float> gather_rows<float>(const nn::MatrixF&, const std::vector<std::int64_t>&);
template nn::Matrix<double> gather_rows<double>(const nn::MatrixF&,
                                                const std::vector<std::int64_t>&);

namespace {

// The random-policy loop of both collections; frames rendered only when frame_sink is set.
std::int64_t collect(const CollectOptions& options, int image_size,
                     const std::function<void(const Transition&)>& sink,
                     const std::function<void(const Frame&)>& frame_sink,
                     const std::atomic<bool>* stop) {
  if (options.episodes <= 0) throw std::invalid_argument("collect: episodes must be positive");
  tasks::TaskOptions task_options;
  task_options.action_repeat = options.action_repeat;
  auto task = tasks::make_task(options.task, task_options);
  std::mt19937_64 policy;
  std::uniform_real_distribution<float> uniform(-1.f, 1.f);
  Eigen::VectorXf action(task->action_dim());
  Frame frame;
  frame.task = options.task;
  auto render = [&](std::uint32_t episode, std::uint32_t step) {
    if (!frame_sink) return;
    const tasks::Image& image = task->render(image_size, image_size);
    frame.episode = episode;
    frame.step = step;
    frame.width = image.width;
    frame.height = image.height;
    frame.rgb = image.rgb;
    frame_sink(frame);
  };
  std::int64_t count = 0;
  for (int ep = 0; ep < options.episodes && !(stop && stop->load()); ++ep) {
    // Per-episode seeds, so episode e is the same whatever came before it, and the same as
    // sim_node's episode e under random_agent with the same seed.
    task->reset(tasks::episode_seed(options.seed, std::uint64_t(ep)));
    policy.seed(tasks::random_policy_seed(options.seed, std::uint64_t(ep)));
    render(std::uint32_t(ep), 0);
    Transition t;
    t.task = options.task;
    t.episode = std::uint32_t(ep);
    for (std::uint32_t step = 0; !task->episode_over(); ++step) {
      for (int j = 0; j < action.size(); ++j) action[j] = uniform(policy);
      const Eigen::VectorXf obs = task->observation();
      const auto r = task->step(action);
      if (r.unstable) break;  // not physics: drop it, the episode is over
      t.step = step;
      t.observation.assign(obs.data(), obs.data() + obs.size());
      t.action.assign(action.data(), action.data() + action.size());
      t.reward = r.reward;
      const auto& next = task->observation();
      t.next_observation.assign(next.data(), next.data() + next.size());
      t.terminal = r.terminal;
      t.truncated = r.truncated;
      sink(t);
      render(std::uint32_t(ep), step + 1);
      ++count;
    }
  }
  return count;
}

}  // namespace

std::int64_t collect_random(const CollectOptions& options,
                            const std::function<void(const Transition&)>& sink,
                            const std::atomic<bool>* stop) {
  return collect(options, 0, sink, {}, stop);
}

std::int64_t collect_random_pixels(const CollectOptions& options, int image_size,
                                   const std::function<void(const Transition&)>& sink,
                                   const std::function<void(const Frame&)>& frame_sink,
                                   const std::atomic<bool>* stop) {
  if (image_size < 1) throw std::invalid_argument("collect: the image size must be positive");
  return collect(options, image_size, sink, frame_sink, stop);
}

}  // namespace ntk_sac::pretrain
