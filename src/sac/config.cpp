#include "ntk_sac/sac/config.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <thread>

namespace ntk_sac::sac {

int default_threads(const SacConfig& sac) {
  int widest = 0;
  for (int w : sac.hidden) widest = std::max(widest, w);
  const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
  return widest >= 256 ? std::min(2, cores) : 1;
}

std::string config_directory() {
  if (const char* env = std::getenv("NTK_SAC_CONFIG_DIR")) return env;
#ifdef NTK_SAC_SOURCE_CONFIG_DIR
  if (std::filesystem::is_directory(NTK_SAC_SOURCE_CONFIG_DIR)) return NTK_SAC_SOURCE_CONFIG_DIR;
#endif
#ifdef NTK_SAC_INSTALL_CONFIG_DIR
  return NTK_SAC_INSTALL_CONFIG_DIR;
#else
  return "config";
#endif
}

int TrainConfig::resolved_threads() const {
  if (threads > 0) return threads;
  if (!pixels) return default_threads(sac);
  SacConfig widths;  // the pixel agent's products are at least as large as its trunk's
  widths.hidden = pixel.hidden;
  return default_threads(widths);
}

PixelSacConfig TrainConfig::pixel_agent() const {
  PixelSacConfig p = pixel;
  p.discount = sac.discount;
  p.init_temperature = sac.init_temperature;
  return p;
}

}  // namespace ntk_sac::sac
