#include "ntk_sac/sac/critic.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <stdexcept>
#include <utility>

namespace ntk_sac::sac {

nn::MlpSpec CriticSpec::mlp() const {
  nn::MlpSpec m;
  m.input_dim = obs_dim + action_dim;
  m.hidden = hidden;
  m.output_dim = 1;
  m.activation = activation;
  m.fourier = features;
  return m;
}

std::string CriticSpec::describe() const {
  const std::string fourier = features.enabled() ? ", " + nn::to_string(features.kind) + " " +
                                                       std::to_string(features.width)
                                                 : std::string();
  return "obs " + std::to_string(obs_dim) + ", action " + std::to_string(action_dim) + fourier +
         ", hidden " + nn::format_widths(hidden) + ", " + nn::to_string(activation);
}

DoubleQCritic::DoubleQCritic(const CriticSpec& spec)
    : spec_(spec), q1_(nn::make_mlp<float>(spec.mlp())), q2_(nn::make_mlp<float>(spec.mlp())) {
  group_ =
      std::make_unique<nn::ParameterGroup<float>>(std::vector<nn::Network<float>*>{&q1_, &q2_});
}

DoubleQCritic::DoubleQCritic(const DoubleQCritic& other)
    : spec_(other.spec_), q1_(other.q1_), q2_(other.q2_) {
  group_ =
      std::make_unique<nn::ParameterGroup<float>>(std::vector<nn::Network<float>*>{&q1_, &q2_});
}

void DoubleQCritic::initialize(std::mt19937_64& rng) {
  q1_.initialize(nn::Init::kOrthogonal, rng);
  q2_.initialize(nn::Init::kOrthogonal, rng);
}

void DoubleQCritic::add_to(nn::SafeTensors& st, const std::string& prefix) const {
  st.add_network(q1_, prefix + "Q1.");
  st.add_network(q2_, prefix + "Q2.");
}

void DoubleQCritic::read_from(const nn::SafeTensors& st, const std::string& prefix) {
  st.read_network(q1_, prefix + "Q1.");
  st.read_network(q2_, prefix + "Q2.");
}

std::map<std::string, std::string> critic_metadata(const CriticSpec& spec) {
  std::map<std::string, std::string> m{{"format", "ntk_sac.double_q_critic"},
                                       {"obs_dim", std::to_string(spec.obs_dim)},
                                       {"action_dim", std::to_string(spec.action_dim)},
                                       {"hidden", nn::format_widths(spec.hidden)},
                                       {"activation", nn::to_string(spec.activation)}};
  if (spec.features.enabled()) {  // plain critics' files stay as they were
    char scale[32];
    std::snprintf(scale, sizeof scale, "%.17g", spec.features.scale);
    m["features"] = nn::to_string(spec.features.kind);
    m["fourier_width"] = std::to_string(spec.features.width);
    m["fourier_scale"] = scale;
  }
  return m;
}

void split_min_gradient(const nn::MatrixF& q1, const nn::MatrixF& q2, float weight,
                        nn::RowIndices& rows1, nn::MatrixF& dq1, nn::RowIndices& rows2,
                        nn::MatrixF& dq2) {
  rows1.clear();
  rows2.clear();
  for (Eigen::Index i = 0; i < q1.rows(); ++i) {
    const float w = q1(i, 0) == q2(i, 0) ? weight / 2 : weight;
    if (q1(i, 0) <= q2(i, 0)) {
      dq1(Eigen::Index(rows1.size()), 0) = w;
      rows1.push_back(i);
    }
    if (q2(i, 0) <= q1(i, 0)) {
      dq2(Eigen::Index(rows2.size()), 0) = w;
      rows2.push_back(i);
    }
  }
}

namespace {
std::string shape_text(const std::vector<std::int64_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}
}  // namespace

CriticSpec critic_spec_from_metadata(const nn::SafeTensors& st) {
  const auto format = st.metadata.find("format");
  if (format != st.metadata.end() && format->second == "ntk_sac.pixel_sac_agent")
    throw nn::CheckpointError(st.source + ": a pixel SAC agent (frame_stack " +
                              st.meta("frame_stack") + ", image_size " + st.meta("image_size") +
                              "), not a state critic: a state task needs one of obs_dim floats");
  CriticSpec spec;
  auto integer = [&](const char* key) {
    const std::string& text = st.meta(key);
    std::size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != text.size() || v <= 0)
      throw nn::CheckpointError(st.source + ": metadata '" + key + "' is '" + text +
                                "', not a positive integer");
    return v;
  };
  spec.obs_dim = integer("obs_dim");
  spec.action_dim = integer("action_dim");
  try {
    spec.hidden = nn::parse_widths(st.meta("hidden"));
    spec.activation = nn::parse_activation(st.meta("activation"));
    const auto features = st.metadata.find("features");
    if (features != st.metadata.end()) spec.features.kind = nn::parse_features(features->second);
  } catch (const std::invalid_argument& e) {
    throw nn::CheckpointError(st.source + ": " + e.what());
  }
  if (spec.features.enabled()) {
    spec.features.width = integer("fourier_width");
    const std::string& text = st.meta("fourier_scale");
    char* end = nullptr;
    spec.features.scale = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || !(spec.features.scale > 0) ||
        !std::isfinite(spec.features.scale))
      throw nn::CheckpointError(st.source + ": metadata 'fourier_scale' is '" + text +
                                "', not a positive number");
  }
  return spec;
}

CriticSpec critic_spec_of_file(const nn::SafeTensors& st) {
  const CriticSpec spec = critic_spec_from_metadata(st);
  if (spec.hidden.size() > std::size_t(nn::kMaxMlpHiddenLayers))
    throw nn::CheckpointError(
        st.source + ": metadata 'hidden' gives " + std::to_string(spec.hidden.size()) +
        " hidden layers, more than the limit of " + std::to_string(nn::kMaxMlpHiddenLayers));
  // The Linear layers of each head are 0, 2, 4, ... (an activation between them), after the
  // Fourier features (fourier.linear.*) of a Fourier critic.
  std::set<std::string> expected;
  const std::size_t fourier = spec.features.enabled() ? 1 : 0;
  for (const char* head : {"Q1.", "Q2."}) {
    int in = spec.obs_dim + spec.action_dim;
    for (std::size_t i = 0; i <= spec.hidden.size() + fourier; ++i) {
      const bool features = i < fourier;
      const std::size_t k = i - fourier;  // index among the MLP's Linear layers
      const int out = features ? spec.features.width : k < spec.hidden.size() ? spec.hidden[k] : 1;
      const std::string layer =
          head + (features ? std::string("fourier.linear") : std::to_string(2 * k)) + ".";
      for (const auto& [name, shape] :
           {std::pair<std::string, std::vector<std::int64_t>>{layer + "weight", {out, in}},
            {layer + "bias", {out}}}) {
        const auto it = st.tensors().find(name);
        if (it == st.tensors().end())
          throw nn::CheckpointError(st.source + ": tensor '" + name +
                                    "' is missing (metadata: " + spec.describe() + ")");
        if (it->second.shape != shape)
          throw nn::CheckpointError(st.source + ": tensor '" + name + "' has shape " +
                                    shape_text(it->second.shape) + ", the metadata (hidden " +
                                    nn::format_widths(spec.hidden) + ") needs " +
                                    shape_text(shape));
        expected.insert(name);
      }
      in = out;
    }
  }
  for (const auto& [name, tensor] : st.tensors())
    if (!expected.count(name))
      throw nn::CheckpointError(st.source + ": unknown tensor '" + name +
                                "' (a critic file holds Q1.* and Q2.* only)");
  try {
    nn::check_mlp_spec(spec.mlp());
  } catch (const std::invalid_argument& e) {
    throw nn::CheckpointError(st.source + ": " + e.what());
  }
  return spec;
}

namespace {

template <typename T>
void write_critic(const std::string& path, const CriticSpec& spec, const nn::Network<T>& q1,
                  const nn::Network<T>& q2, const std::map<std::string, std::string>& extra) {
  nn::SafeTensors st;
  st.metadata = extra;
  for (const auto& [k, v] : critic_metadata(spec)) st.metadata[k] = v;
  // F32 on disk whatever the training precision: convert through float networks.
  nn::Network<float> f1 = nn::make_mlp<float>(spec.mlp()), f2 = nn::make_mlp<float>(spec.mlp());
  if (f1.num_parameters() != q1.num_parameters() || f2.num_parameters() != q2.num_parameters())
    throw std::invalid_argument("save_critic: networks do not match " + spec.describe());
  f1.copy_parameters_from(q1);
  f2.copy_parameters_from(q2);
  st.add_network(f1, "Q1.");
  st.add_network(f2, "Q2.");
  nn::save_safetensors(path, st);
}

}  // namespace

void save_critic(const std::string& path, const DoubleQCritic& critic,
                 const std::map<std::string, std::string>& extra) {
  write_critic(path, critic.spec(), critic.q1(), critic.q2(), extra);
}
void save_critic(const std::string& path, const CriticSpec& spec, const nn::Network<float>& q1,
                 const nn::Network<float>& q2, const std::map<std::string, std::string>& extra) {
  write_critic(path, spec, q1, q2, extra);
}
void save_critic(const std::string& path, const CriticSpec& spec, const nn::Network<double>& q1,
                 const nn::Network<double>& q2, const std::map<std::string, std::string>& extra) {
  write_critic(path, spec, q1, q2, extra);
}

DoubleQCritic load_critic(const std::string& path) {
  const nn::SafeTensors st = nn::load_safetensors(path);
  DoubleQCritic critic(critic_spec_of_file(st));
  critic.read_from(st);
  return critic;
}

namespace {
void check_spec(const nn::SafeTensors& st, const CriticSpec& expected) {
  const CriticSpec found = critic_spec_of_file(st);
  if (found != expected)
    throw nn::CheckpointError(st.source + ": critic is " + found.describe() + "; this run needs " +
                              expected.describe());
}
}  // namespace

void load_critic(const std::string& path, DoubleQCritic& critic) {
  const nn::SafeTensors st = nn::load_safetensors(path);
  check_spec(st, critic.spec());
  critic.read_from(st);
}

void check_critic_file(const std::string& path, const CriticSpec& expected) {
  const nn::SafeTensors st = nn::load_safetensors(path);
  check_spec(st, expected);
  DoubleQCritic probe(expected);  // names and shapes of every tensor, too
  probe.read_from(st);
}

}  // namespace ntk_sac::sac
