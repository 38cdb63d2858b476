// libFuzzer target: the safetensors reader and the critic-file checks every critic goes through
// (`ntk --critic`, `train --critic-init`, `pretrain --init`). A CheckpointError is a clean
// refusal; anything else (a crash, a sanitizer report, another exception) is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/sac/critic.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ntk_sac;
  try {
    const nn::SafeTensors st =
        nn::parse_safetensors(std::string(reinterpret_cast<const char*>(data), size), "input");
    sac::DoubleQCritic critic(sac::critic_spec_of_file(st));
    critic.read_from(st);
  } catch (const nn::CheckpointError&) {
  }
  return 0;
}
