#include "ntk_sac/support/duration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace ntk_sac::support {

std::string format_duration(double seconds) {
  // Beyond ~100 years an ETA means "not in this lifetime"; clamping keeps the cast defined.
  if (!std::isfinite(seconds) || seconds < 0) return "unknown";
  const long long s = static_cast<long long>(std::min(seconds, 3.2e9));
  char buf[40];
  std::snprintf(buf, sizeof buf, "%lldh%02lldm%02llds", s / 3600, s / 60 % 60, s % 60);
  return buf;
}

}  // namespace ntk_sac::support
