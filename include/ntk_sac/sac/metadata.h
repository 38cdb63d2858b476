// Integers of a run checkpoint's metadata, read with their range checked.
#pragma once

#include <cstdint>
#include <sstream>
#include <string>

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

}  // namespace ntk_sac::sac
