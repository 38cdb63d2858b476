// Counts heap allocations of the whole process (operator new is replaced in alloc_counter.cpp),
// so benchmarks can show that a timed loop allocates nothing.
#pragma once

#include <cstdint>

namespace ntk_sac::cli {
std::uint64_t allocation_count();
}  // namespace ntk_sac::cli
