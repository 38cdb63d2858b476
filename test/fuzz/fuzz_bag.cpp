// libFuzzer target: the experience bag reader, through rosbag for bags whose structure checks out
// and through the recovery scanner for the rest, on the default topic or on any topic, and the
// pixel reader (frames beside the transitions; the seed's frames are 16x16) on bags with frames.
// A BagError is a clean refusal; anything else is a finding.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include "ntk_sac/bag/transition_bag.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ntk_sac;
  // rosbag reads files, not buffers.
  static const std::string path = "/tmp/ntk_sac_fuzz_bag." + std::to_string(::getpid()) + ".bag";
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), std::streamsize(size));
  // One read per input (each opens rosbag, ~30 ms): the default topic or any topic by its size.
  bag::ReadOptions options;
  options.topic = size % 2 ? bag::kDefaultTopic : "";
  try {
    bag::read_experience({path}, options);
  } catch (const bag::BagError&) {
  }
  try {
    if (bag::has_frames(path)) bag::read_pixel_experience({path}, options, 3, 16);
  } catch (const bag::BagError&) {
  }
  return 0;
}
