#include "ntk_sac/sac/config.h"

#include <algorithm>
#include <thread>

namespace ntk_sac::sac {

int default_threads(const SacConfig& sac) {
  int widest = 0;
  for (int w : sac.hidden) widest = std::max(widest, w);
  const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
  return widest >= 256 ? std::min(2, cores) : 1;
}

int TrainConfig::resolved_threads() const { return threads > 0 ? threads : default_threads(sac); }

}  // namespace ntk_sac::sac
