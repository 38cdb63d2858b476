// MuJoCo 2.2.2 process-wide plumbing: error/warning handlers, guarded calls, model loading.
//
// MuJoCo 2.2.2's mju_error() calls mju_user_error and, if that handler returns, carries on with
// the failed operation (e.g. mj_stackAlloc hands out memory past the stack). Throwing a C++
// exception through MuJoCo's C frames is not safe either. So errors are turned into a longjmp back
// to the innermost guarded_call() on the same thread, which then reports failure; the mjData
// involved must be reset (mj_resetData) before further use. An error outside any guarded call is
// printed and aborts the process, as MuJoCo's own handler would exit.
//
// Warnings are printed to stderr once per kind (the message with its numbers removed). With the
// handlers installed MuJoCo writes no MUJOCO_LOG.TXT and never waits on stdin.
#pragma once

#include <mujoco/mujoco.h>

#include <string>
#include <type_traits>

namespace ntk_sac::tasks {

/// Installs the handlers (idempotent, thread-safe). Every entry point of this library calls it.
void install_mujoco_handlers();

/// Runs fn(context); returns false if MuJoCo raised an error inside it (see above). `fn` must not
/// have automatic objects with destructors between its frame and MuJoCo's (a longjmp skips them).
bool guarded_call(void (*fn)(void*), void* context) noexcept;

/// guarded_call for a callable, e.g. guarded([&] { mj_step(m, d); }).
template <class F>
bool guarded(F&& f) noexcept {
  return guarded_call([](void* c) { (*static_cast<std::remove_reference_t<F>*>(c))(); },
                      static_cast<void*>(&f));
}

/// Message of the last MuJoCo error caught on this thread.
const char* last_mujoco_error();

/// Number of MuJoCo warnings seen by the handler in this process (all kinds, printed or not).
long mujoco_warning_count();

/// Loads an MJCF file; throws std::runtime_error with the path and MuJoCo's message on failure.
mjModel* load_model(const std::string& path);

}  // namespace ntk_sac::tasks
