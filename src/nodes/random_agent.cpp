// random_agent: uniform random actions for sim_node (see include/ntk_sac/ros/random_agent.h).
#include "ntk_sac/ros/random_agent.h"

#include "ntk_sac/ros/params.h"

int main(int argc, char** argv) {
  return ntk_sac::ros_nodes::run_node<ntk_sac::ros_nodes::RandomAgent>(argc, argv, "random_agent");
}
