// libFuzzer target: the experience bag reader, through rosbag for bags whose structure checks out
// and through the recovery scanner for the rest, on the default topic or on any topic, and the
// pixel reader (frames beside the transitions; the seed's frames are 16x16) on bags with frames.
// A BagError is a clean refusal; anything else is a finding.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "ntk_sac/bag/transition_bag.h"

namespace {

// rosbag reads files, not buffers: each input is written to this process's file, removed when
// the fuzzer exits (libFuzzer ends with exit(), which runs static destructors).
struct InputFile {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("ntk_sac_fuzz_bag." + std::to_string(::getpid()) + ".bag"))
                               .string();
  ~InputFile() { std::filesystem::remove(path); }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ntk_sac;
  static const InputFile input;
  const std::string& path = input.path;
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
