// Private-parameter helpers shared by the nodes: defaults live in code, config/*.yaml documents
// them.
#pragma once

#include <ros/ros.h>

#include <charconv>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace ntk_sac::ros_nodes {

/// `pnh`'s parameter `name`, or `fallback` if it is not set. A parameter of the wrong type throws
/// std::invalid_argument naming it (roscpp would silently return the fallback).
template <typename T>
T param(const ros::NodeHandle& pnh, const std::string& name, const T& fallback) {
  if (!pnh.hasParam(name)) return fallback;
  T value;
  if (!pnh.getParam(name, value)) {
    throw std::invalid_argument("parameter " + pnh.resolveName(name) + " has the wrong type");
  }
  return value;
}

/// Doubles also accept integers and numeric strings: roslaunch types a value like 1e-6 (no '.')
/// as a string, and `_lr:=1e-6` on the command line does the same.
template <>
inline double param<double>(const ros::NodeHandle& pnh, const std::string& name,
                            const double& fallback) {
  if (!pnh.hasParam(name)) return fallback;
  double value = 0;
  int whole = 0;
  std::string text;
  if (pnh.getParam(name, value)) return value;
  if (pnh.getParam(name, whole)) return whole;
  if (pnh.getParam(name, text)) {
    std::size_t used = 0;
    try {
      value = std::stod(text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != 0 && used == text.size()) return value;
  }
  throw std::invalid_argument("parameter " + pnh.resolveName(name) + " must be a number");
}

/// Integer list parameter (e.g. hidden widths), or `fallback`. Also accepts a string "256,256" or
/// "[256, 256]" (what `rosrun ... _hidden:=[256,256]` sets).
inline std::vector<int> int_list_param(const ros::NodeHandle& pnh, const std::string& name,
                                       const std::vector<int>& fallback) {
  if (!pnh.hasParam(name)) return fallback;
  std::vector<int> value;
  if (pnh.getParam(name, value)) return value;
  std::string text;
  if (!pnh.getParam(name, text)) {
    throw std::invalid_argument("parameter " + pnh.resolveName(name) +
                                " must be a list of integers");
  }
  value.clear();
  std::string token;
  for (char c : text + ",") {
    if (c == ',') {
      if (token.empty()) continue;
      int v = 0;
      const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), v);
      if (error != std::errc() || end != token.data() + token.size())
        throw std::invalid_argument("parameter " + pnh.resolveName(name) + " is '" + text + "': '" +
                                    token + "' is not an integer");
      value.push_back(v);
      token.clear();
    } else if (c != '[' && c != ']' && c != ' ') {
      token += c;
    }
  }
  return value;
}

/// Throws std::invalid_argument "parameter <name> is <value>: must be in [lo, hi]" unless it is
/// (a value that would overflow a ROS duration, a buffer or a render target).
inline void require_range(double value, double lo, double hi, const ros::NodeHandle& pnh,
                          const std::string& name) {
  if (value >= lo && value <= hi) return;
  char text[96];
  std::snprintf(text, sizeof text, " is %g: must be in [%g, %g]", value, lo, hi);
  throw std::invalid_argument("parameter " + pnh.resolveName(name) + text);
}

/// Throws std::invalid_argument "parameter <name> <what>" unless `ok`.
inline void require(bool ok, const ros::NodeHandle& pnh, const std::string& name,
                    const std::string& what) {
  if (!ok) throw std::invalid_argument("parameter " + pnh.resolveName(name) + " " + what);
}

template <typename Node, typename = void>
struct has_exit_code : std::false_type {};
template <typename Node>
struct has_exit_code<Node, std::void_t<decltype(std::declval<const Node&>().exit_code())>>
    : std::true_type {};

/// Runs a node's wrapper class: constructs it (reporting a construction error as ROS_FATAL and
/// exit code 1) and spins. The body of every main() in src/nodes/.
template <typename Node>
int run_node(int argc, char** argv, const char* name) {
  ros::init(argc, argv, name);
  try {
    ros::NodeHandle nh, pnh("~");
    Node node(nh, pnh);
    ros::spin();
    if constexpr (has_exit_code<Node>::value) return node.exit_code();  // a failure in a callback
  } catch (const std::exception& e) {
    ROS_FATAL("%s: %s", name, e.what());
    std::fprintf(stderr, "%s: %s\n", name, e.what());
    return 1;
  }
  return 0;
}

}  // namespace ntk_sac::ros_nodes
