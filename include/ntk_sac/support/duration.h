// Durations as the progress lines of long jobs print them.
#pragma once

#include <string>

namespace ntk_sac::support {

/// `seconds` as "<h>h<mm>m<ss>s" (e.g. 3725.9 -> "1h02m05s"), whole seconds rounded down; hours
/// grow past 24 rather than wrapping. Negative or non-finite values give "unknown": an ETA whose
/// rate is not known yet.
std::string format_duration(double seconds);

}  // namespace ntk_sac::support
