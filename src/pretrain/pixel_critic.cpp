#include "ntk_sac/pretrain/pixel_critic.h"

#include <cmath>
#include <stdexcept>

#include "ntk_sac/nn/encoder.h"
#include "ntk_sac/nn/mlp.h"
#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/pretrain/ntk.h"
#include "ntk_sac/sac/pixel_agent.h"

namespace ntk_sac::pretrain {
namespace {

const char* const kPrefixes[3] = {"encoder.", "Q1.trunk.", "Q2.trunk."};

template <typename T>
std::array<const nn::Network<T>*, 3> networks(const PixelCritic<T>& c) {
  return {&c.encoder(), &c.head(0), &c.head(1)};
}

std::map<std::string, std::string> file_metadata(const PixelCriticSpec& s) {
  sac::PixelSacAgent agent(s.action_dim, pixel_agent_config(s), 0);
  return agent.pixel_critic_metadata();
}

template <typename T>
void read_critic(const nn::SafeTensors& st, PixelCritic<T>& c) {
  // Every tensor under each prefix, with its name and shape, and no other.
  st.read_network(c.encoder(), kPrefixes[0]);
  st.read_network(c.head(0), kPrefixes[1]);
  st.read_network(c.head(1), kPrefixes[2]);
}

int meta_int(const nn::SafeTensors& st, const std::string& key) {
  const std::string& v = st.meta(key);
  try {
    std::size_t used = 0;
    const int n = std::stoi(v, &used);
    if (used == v.size()) return n;
  } catch (const std::exception&) {
  }
  throw nn::CheckpointError(st.source + ": metadata '" + key + "' is '" + v + "', not an integer");
}

}  // namespace

sac::PixelSacConfig pixel_agent_config(const PixelCriticSpec& s) {
  sac::PixelSacConfig c;
  c.image_size = s.image_size;
  c.frame_stack = s.frame_stack;
  c.filters = s.filters;
  c.strides = s.strides;
  c.feature_dim = s.feature_dim;
  c.hidden = s.hidden;
  c.decoder = false;
  c.batch_size = 1;
  c.replay_capacity = s.frame_stack + 1;
  return c;
}

template <typename T>
std::unique_ptr<PixelCritic<T>> make_pixel_critic(const PixelCriticSpec& spec, std::uint64_t seed) {
  sac::PixelSacAgent agent(spec.action_dim, pixel_agent_config(spec), seed);
  nn::SafeTensors st;
  agent.save_critic(st);
  auto critic = std::make_unique<PixelCritic<T>>(spec);
  read_critic(st, *critic);
  return critic;
}

template <typename T>
void save_pixel_critic(const std::string& path, const PixelCritic<T>& critic) {
  nn::SafeTensors st;
  st.metadata = critic.metadata;
  for (const auto& [k, v] : file_metadata(critic.spec())) st.metadata[k] = v;
  const auto nets = networks(critic);
  std::vector<float> values;
  for (std::size_t i = 0; i < 3; ++i) {
    const auto params = nets[i]->parameters();
    for (const auto& p : nets[i]->named_parameters(kPrefixes[i])) {
      values.assign(params.data() + p.offset, params.data() + p.offset + p.size);
      st.add(p.name, p.shape, values.data());
    }
  }
  nn::save_safetensors(path, st);
}

template <typename T>
std::unique_ptr<PixelCritic<T>> load_pixel_critic(const std::string& path) {
  const nn::SafeTensors st = nn::load_safetensors(path);
  const auto format = st.metadata.find("format");
  if (format == st.metadata.end() || format->second != "ntk_sac.pixel_critic") {
    const bool state = st.metadata.count("obs_dim") != 0;
    throw nn::CheckpointError(
        path + ": not a pixel critic (" +
        (state
             ? "a state critic of obs_dim " + st.metadata.at("obs_dim")
             : "format '" + (format == st.metadata.end() ? std::string() : format->second) + "'") +
        "); a pixel bag needs a pixel critic file (`ntk_sac pretrain --bag PIXELBAG` writes one)");
  }
  PixelCriticSpec spec;
  spec.action_dim = meta_int(st, "action_dim");
  spec.image_size = meta_int(st, "image_size");
  spec.frame_stack = meta_int(st, "frame_stack");
  spec.filters = meta_int(st, "filters");
  spec.feature_dim = meta_int(st, "feature_dim");
  try {
    spec.strides = nn::parse_widths(st.meta("strides"));
    spec.hidden = nn::parse_widths(st.meta("hidden"));
    pixel_agent_config(spec).validate();
    if (spec.action_dim < 1 || spec.action_dim > 1024)
      throw std::invalid_argument("action_dim " + std::to_string(spec.action_dim) +
                                  " is not in [1, 1024]");
  } catch (const std::invalid_argument& e) {
    throw nn::CheckpointError(path + ": bad architecture in the metadata: " + e.what());
  }
  auto critic = std::make_unique<PixelCritic<T>>(spec);
  read_critic(st, *critic);
  const auto architecture = file_metadata(spec);
  for (const auto& [k, v] : st.metadata)
    if (!architecture.count(k)) critic->metadata[k] = v;
  return critic;
}

bool is_pixel_critic_file(const std::string& path) {
  try {
    const auto st = nn::load_safetensors(path);
    const auto format = st.metadata.find("format");
    return format != st.metadata.end() && format->second == "ntk_sac.pixel_critic";
  } catch (const std::exception&) {
    return false;
  }
}

template std::unique_ptr<PixelCritic<float>> make_pixel_critic<float>(const PixelCriticSpec&,
                                                                      std::uint64_t);
template std::unique_ptr<PixelCritic<double>> make_pixel_critic<double>(const PixelCriticSpec&,
                                                                        std::uint64_t);
template void save_pixel_critic<float>(const std::string&, const PixelCritic<float>&);
template void save_pixel_critic<double>(const std::string&, const PixelCritic<double>&);
template std::unique_ptr<PixelCritic<float>> load_pixel_critic<float>(const std::string&);
template std::unique_ptr<PixelCritic<double>> load_pixel_critic<double>(const std::string&);

// ---- J_SUR ----------------------------------------------------------------------------------

template <typename T>
std::array<double, 2> PixelSurrogateObjective<T>::evaluate(
    PixelCritic<T>& critic, const nn::Matrix<T>& obs2, const nn::Matrix<T>& action2,
    const nn::Vector<T>& u, const ObjectiveCoefficients& c, nn::Vector<T>& grad) {
  if (obs2.rows() == 0 || obs2.rows() % 2)
    throw std::invalid_argument("objective: the batch [x; x'] needs an even, positive row count");
  if (u.size() != Eigen::Index(critic.num_parameters()))
    throw std::invalid_argument("surrogate: U has the wrong size");
  const Eigen::Index b = obs2.rows() / 2;
  twin_.parameters() = critic.parameters() + T(c.mu) * u;
  critic.forward(obs2, action2);
  twin_.forward(obs2, action2);
  const auto e = Eigen::Index(critic.encoder_parameters());
  const double s_encoder = u.head(e).template cast<double>().squaredNorm();
  std::array<double, 2> j{0, 0};
  for (int k = 0; k < 2; ++k) {
    const auto size = Eigen::Index(critic.head(k).num_parameters());
    const double s =
        s_encoder +
        u.segment(Eigen::Index(critic.head_offset(k)), size).template cast<double>().squaredNorm();
    const nn::VectorD d =
        (twin_.q(k).col(0).template cast<double>() - critic.q(k).col(0).template cast<double>()) /
        c.mu;
    const double scale = s / (double(b) * c.mu);
    auto& w = weights_[std::size_t(k)];
    w.resize(2 * b, 1);
    for (Eigen::Index i = 0; i < b; ++i) {  // as SurrogateObjective::evaluate
      const double di = d[i], dn = d[b + i], sg = di * dn > 0 ? 1.0 : (di * dn < 0 ? -1.0 : 0.0);
      j[std::size_t(k)] += c.a * s * di * di - c.b * s * std::abs(di * dn);
      w(i, 0) = T(scale * (2 * c.a * di - c.b * sg * dn));
      w(b + i, 0) = T(scale * (-c.b * sg * di));
    }
    j[std::size_t(k)] /= double(b);
  }
  critic.backward(&weights_[0], &weights_[1]);
  twin_.backward(&weights_[0], &weights_[1]);
  grad = twin_.gradients() - critic.gradients();
  return j;
}

template class PixelSurrogateObjective<float>;
template class PixelSurrogateObjective<double>;

}  // namespace ntk_sac::pretrain
