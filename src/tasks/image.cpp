// PNG files through libpng's simplified API (png_image_*), which reports errors by return value
// instead of libpng's usual longjmp.
#include "ntk_sac/tasks/image.h"

#include <png.h>

#include <stdexcept>
#include <string_view>
#include <vector>

#include "ntk_sac/support/atomic_file.h"

namespace ntk_sac::tasks {

void write_png(const std::string& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != static_cast<size_t>(image.width) * image.height * 3) {
    throw std::invalid_argument("write_png " + path + ": image size and pixel data disagree");
  }
  png_image png = {};
  png.version = PNG_IMAGE_VERSION;
  png.width = static_cast<png_uint_32>(image.width);
  png.height = static_cast<png_uint_32>(image.height);
  png.format = PNG_FORMAT_RGB;
  // Encoded in memory first (a first call sizes it), then written atomically.
  png_alloc_size_t size = 0;
  std::vector<unsigned char> bytes;
  if (png_image_write_to_memory(&png, nullptr, &size, 0, image.rgb.data(), 0, nullptr)) {
    bytes.resize(size);
    if (png_image_write_to_memory(&png, bytes.data(), &size, 0, image.rgb.data(), 0, nullptr))
      bytes.resize(size);
    else
      bytes.clear();
  }
  if (bytes.empty()) throw std::runtime_error("write_png " + path + ": " + png.message);
  support::write_file_atomically(
      path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

Image read_png(const std::string& path) {
  png_image png = {};
  png.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&png, path.c_str())) {
    throw std::runtime_error("read_png " + path + ": " + png.message);
  }
  png.format = PNG_FORMAT_RGB;
  Image image;
  image.width = static_cast<int>(png.width);
  image.height = static_cast<int>(png.height);
  image.rgb.resize(PNG_IMAGE_SIZE(png));
  if (!png_image_finish_read(&png, nullptr, image.rgb.data(), 0, nullptr)) {
    png_image_free(&png);
    throw std::runtime_error("read_png " + path + ": " + png.message);
  }
  return image;
}

}  // namespace ntk_sac::tasks
