// Helpers for the rostests: collect messages of a topic from an AsyncSpinner and wait for them,
// start and wait for node processes, and the tests' common main.
#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "common/run_files.h"

namespace ntk_sac::test {

/// Subscribes to `topic` and keeps every message; wait_for() blocks (wall time) for a predicate.
template <typename M>
class Collector {
 public:
  Collector(ros::NodeHandle& nh, const std::string& topic, std::size_t queue = 1000) {
    sub_ = nh.subscribe<M>(
        topic, queue,
        [this](const typename M::ConstPtr& msg) {
          std::lock_guard<std::mutex> lock(mutex_);
          messages_.push_back(*msg);
          cv_.notify_all();
        },
        ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
  }

  /// Waits until some message received from index `from` on satisfies `pred`; returns its index or
  /// -1.
  long wait_for(const std::function<bool(const M&)>& pred, double timeout = 10.0,
                std::size_t from = 0) {
    std::unique_lock<std::mutex> lock(mutex_);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
    std::size_t i = from;
    while (true) {
      for (; i < messages_.size(); ++i) {
        if (pred(messages_[i])) return static_cast<long>(i);
      }
      if (cv_.wait_until(lock, deadline) == std::cv_status::timeout) {
        for (; i < messages_.size(); ++i) {
          if (pred(messages_[i])) return static_cast<long>(i);
        }
        return -1;
      }
    }
  }
  bool wait_any(double timeout = 10.0, std::size_t from = 0) {
    return wait_for([](const M&) { return true; }, timeout, from) >= 0;
  }
  std::size_t size() {
    std::lock_guard<std::mutex> lock(mutex_);
    return messages_.size();
  }
  M at(std::size_t i) {
    std::lock_guard<std::mutex> lock(mutex_);
    return messages_.at(i);
  }
  M last() {
    std::lock_guard<std::mutex> lock(mutex_);
    return messages_.back();
  }
  std::size_t publishers() const { return sub_.getNumPublishers(); }

 private:
  // The subscriber last, so that it is destroyed first: its destructor waits for a callback under
  // way, which must still find the messages, the mutex and the condition variable alive.
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<M> messages_;
  ros::Subscriber sub_;
};

/// The built programs live next to the test executables (devel/lib/ntk_sac).
inline std::filesystem::path sibling(const std::string& name) {
  return std::filesystem::read_symlink("/proc/self/exe").parent_path() / name;
}

/// Starts `args[0]` with `args` (a node: ROS remappings and _param:=value work as on a shell),
/// its standard output and error into the file `output` if given.
inline pid_t spawn(const std::vector<std::string>& args, const std::string& output = {}) {
  const pid_t pid = fork();
  if (pid == 0) {
    if (!output.empty()) {
      const int fd = open(output.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd < 0) _exit(126);
      dup2(fd, 1);
      dup2(fd, 2);
    }
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

/// The exit code of `pid` (128 + signal if killed), or -1 after `timeout` seconds (it is killed).
inline int wait_exit(pid_t pid, double timeout) {
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout);
  int status = 0;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (ros::WallTime::now() > end) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return -1;
    }
    ros::WallDuration(0.05).sleep();
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/// Runs node `program` with `params` under a new name; expects it to stop at once with
/// exit code 1 and `message` in its output (a bad parameter is named).
inline void expect_node_refuses(const std::string& program, const std::vector<std::string>& params,
                                const std::string& message) {
  SCOPED_TRACE(program + " with " + (params.empty() ? "" : params.front()));
  char dir[] = "/tmp/ntk_sac_rostest_refuses_XXXXXX";
  ASSERT_NE(mkdtemp(dir), nullptr);
  const std::string output = std::string(dir) + "/output.txt";
  // A name of its own each time: private parameters stay on the master after the node.
  static int runs = 0;
  std::vector<std::string> args{sibling(program).string(),
                                "__name:=refuses_" + std::to_string(++runs), "__ns:=/refuses"};
  args.insert(args.end(), params.begin(), params.end());
  EXPECT_EQ(wait_exit(spawn(args, output), 20.0), 1) << "not stopped at once with exit code 1";
  const std::string text = read_file(output);
  EXPECT_NE(text.find(message), std::string::npos) << text;
  std::filesystem::remove_all(dir);
}

/// A graph test given a run directory (~run_dir) and a settings file (~settings) by its .test.
class RunDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string run_dir;
    ASSERT_TRUE(ros::param::get("~run_dir", run_dir));
    run_dir_ = run_dir;
    ASSERT_TRUE(ros::param::get("~settings", settings_));
  }
  std::filesystem::path run_dir_;
  std::string settings_;
};

/// Runs `ntk_sac train ARGS --out OUT` with the settings file's keys as options, its output into
/// the file `log`; returns the shell's exit status.
inline int cli_train(const std::string& args, const std::filesystem::path& out,
                     const std::string& settings, const std::filesystem::path& log) {
  const std::string command = sibling("ntk_sac").string() + " train " + args + " --out " +
                              out.string() + as_options(settings_of(settings)) + " > " +
                              log.string() + " 2>&1";
  return std::system(command.c_str());
}

/// Waits (wall time) until `pub` has at least `n` subscribers.
inline bool wait_subscribers(const ros::Publisher& pub, std::size_t n = 1, double timeout = 10.0) {
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout);
  while (pub.getNumSubscribers() < n) {
    if (ros::WallTime::now() > end) return false;
    ros::WallDuration(0.01).sleep();
  }
  return true;
}

/// The body of every rostest's main: gtest and the node `name`, callbacks on an AsyncSpinner of
/// `spinner_threads` while the tests run.
inline int run_graph_tests(int argc, char** argv, const char* name, int spinner_threads) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, name);
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(spinner_threads);
  spinner.start();
  const int result = RUN_ALL_TESTS();
  spinner.stop();
  ros::shutdown();
  return result;
}

}  // namespace ntk_sac::test
