// 8-bit RGB images (rows top-down) and PNG files.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace ntk_sac::tasks {

struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  ///< height * width * 3, row-major, first row at the top
};

/// Writes an 8-bit RGB PNG atomically (support/atomic_file.h: a symlink at `path` is replaced, not
/// followed); throws std::runtime_error naming the file on failure.
void write_png(const std::string& path, const Image& image);
/// Reads a PNG as 8-bit RGB (palette, grey and alpha are converted); throws std::runtime_error.
Image read_png(const std::string& path);

}  // namespace ntk_sac::tasks
