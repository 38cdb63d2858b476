// Counts the process's heap allocations, so that benchmarks, tests and `ntk_sac bench` can show
// that hot loops allocate nothing after warm-up. Linking the ntk_sac_allocation_counter object
// library into an executable interposes malloc, calloc, realloc and the aligned allocators
// (forwarded to glibc's own): Eigen allocates with malloc and libstdc++'s operator new calls
// malloc, so every allocation is seen, on every thread. Under AddressSanitizer, which owns malloc,
// the counting goes through its allocation hook instead.
#pragma once

#include <cstddef>
#include <cstdint>

namespace ntk_sac::support {

/// Allocations made by the process so far.
std::uint64_t allocation_count();

/// Bytes the process holds on the heap now (glibc's count; AddressSanitizer's under it).
std::size_t heap_bytes();

/// Allocations made by `f()` (by any thread while it runs).
template <typename F>
std::uint64_t allocations_during(F&& f) {
  const std::uint64_t before = allocation_count();
  f();
  return allocation_count() - before;
}

}  // namespace ntk_sac::support
