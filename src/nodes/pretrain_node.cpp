// pretrain_node: critic pretraining as a ROS service (see include/ntk_sac/ros/pretrain_node.h).
#include "ntk_sac/ros/pretrain_node.h"

#include "ntk_sac/ros/params.h"

int main(int argc, char** argv) {
  return ntk_sac::ros_nodes::run_node<ntk_sac::ros_nodes::PretrainNode>(argc, argv,
                                                                        "pretrain_node");
}
