// Helpers for the rostests: collect messages of a topic from an AsyncSpinner and wait for them,
// start and wait for node processes, and the tests' common main.
#pragma once

#include <gtest/gtest.h>
#include <ros/ros.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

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
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<M> messages_;
};

/// The built programs live next to the test executables (devel/lib/ntk_sac).
inline std::filesystem::path sibling(const std::string& name) {
  return std::filesystem::read_symlink("/proc/self/exe").parent_path() / name;
}

/// Starts `args[0]` with `args` (a node: ROS remappings and _param:=value work as on a shell).
inline pid_t spawn(const std::vector<std::string>& args) {
  const pid_t pid = fork();
  if (pid == 0) {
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
