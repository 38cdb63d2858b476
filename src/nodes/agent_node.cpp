// agent_node: SAC trained online against sim_node (see include/ntk_sac/ros/agent_node.h).
#include "ntk_sac/ros/agent_node.h"

#include "ntk_sac/ros/params.h"

int main(int argc, char** argv) {
  return ntk_sac::ros_nodes::run_node<ntk_sac::ros_nodes::AgentNode>(argc, argv, "agent_node");
}
