// libFuzzer target: the YAML readers of settings files: a task preset (config/tasks/<task>.yaml)
// and a run's config.yaml. std::invalid_argument naming the file is a clean refusal; anything
// else is a finding.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "ntk_sac/pretrain/pretrainer.h"
#include "ntk_sac/sac/config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ntk_sac;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    pretrain::PretrainConfig config;
    pretrain::apply_preset_text(text, "preset.yaml", config);
  } catch (const std::invalid_argument&) {
  }
  try {
    sac::train_config_from_yaml(text);
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
