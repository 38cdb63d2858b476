// For the tests of error messages: what a call throws, and a check that a text names something.
#pragma once

#include <gtest/gtest.h>

#include <exception>
#include <string>

namespace ntk_sac::test {

/// The message of the `E` that `f()` throws, or "(no error)". Anything else it throws escapes
/// (and fails the test).
template <typename E = std::exception, typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace ntk_sac::test

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE(std::string(text).find(part), std::string::npos) << "in: " << (text)
