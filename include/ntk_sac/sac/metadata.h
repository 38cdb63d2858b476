// What run checkpoints store besides networks: metadata integers, read with their range checked,
// and Adam optimisers' states.
#pragma once

#include <cstdint>
#include <sstream>
#include <string>

#include "ntk_sac/nn/optim.h"
#include "ntk_sac/nn/safetensors.h"

namespace ntk_sac::sac {

/// Metadata `key` of `st` as an integer in [lo, hi]; nn::CheckpointError naming the file, the key
/// and the range otherwise (a damaged or edited checkpoint).
inline std::int64_t metadata_integer(const nn::SafeTensors& st, const std::string& key,
                                     std::int64_t lo, std::int64_t hi) {
  const std::string& text = st.meta(key);
  std::int64_t v = 0;
  std::istringstream in(text);
  if (!(in >> v) || !in.eof() || v < lo || v > hi)
    throw nn::CheckpointError(st.source + ": metadata '" + key + "' is '" + text +
                              "', not an integer in [" + std::to_string(lo) + ", " +
                              std::to_string(hi) + "]");
  return v;
}

/// An Adam's moments as tensors `name`.exp_avg and `name`.exp_avg_sq, its step count as metadata
/// `name`.step (torch.optim.Adam's state names).
inline void add_adam(nn::SafeTensors& st, const std::string& name, const nn::Adam<float>& opt) {
  const auto n = std::int64_t(opt.first_moment().size());
  st.add(name + ".exp_avg", {n}, opt.first_moment().data());
  st.add(name + ".exp_avg_sq", {n}, opt.second_moment().data());
  st.metadata[name + ".step"] = std::to_string(opt.steps());
}

/// The state add_adam stored, into an Adam of the same size (shapes and the step count checked).
inline void read_adam(const nn::SafeTensors& st, const std::string& name, nn::Adam<float>& opt) {
  const auto n = std::int64_t(opt.first_moment().size());
  st.read(name + ".exp_avg", {n}, opt.first_moment().data());
  st.read(name + ".exp_avg_sq", {n}, opt.second_moment().data());
  opt.set_steps(metadata_integer(st, name + ".step", 0, std::int64_t(1) << 53));
}

}  // namespace ntk_sac::sac
