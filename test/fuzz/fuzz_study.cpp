// libFuzzer target: the study file reader (docs/studies.md) and the expansion into runs.
// std::invalid_argument naming the file is a clean refusal; anything else is a finding.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "ntk_sac/study/study.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ntk_sac;
  try {
    const study::StudyFile s =
        study::parse_study(std::string(reinterpret_cast<const char*>(data), size), "study.yaml");
    study::expand(s, "/nonexistent/study");
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
