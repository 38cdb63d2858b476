// sim_node: a MuJoCo task as a lockstep ROS simulator (see include/ntk_sac/ros/sim_node.h).
#include "ntk_sac/ros/sim_node.h"

#include "ntk_sac/ros/params.h"

int main(int argc, char** argv) {
  return ntk_sac::ros_nodes::run_node<ntk_sac::ros_nodes::SimNode>(argc, argv, "sim_node");
}
