// Directories of their own for the files tests write: under the system's temporary directory,
// named after the running test and the process, so that tests and concurrent test runs never
// share one.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace ntk_sac::test {

/// A path for the directory `name` of the running test, removed if it exists, not created (the
/// code under test makes it).
inline std::filesystem::path fresh_dir(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string test =
      info ? std::string(info->test_suite_name()) + "_" + info->name() : "no_test";
  const auto dir = std::filesystem::temp_directory_path() /
                   ("ntk_sac_" + test + "_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  return dir;
}

/// Each test gets a fresh, empty directory, removed after it.
class ScratchDirTest : public ::testing::Test {
 protected:
  void SetUp() override { std::filesystem::create_directories(dir_ = fresh_dir("scratch")); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  /// The file `name` in the test's directory.
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

}  // namespace ntk_sac::test
