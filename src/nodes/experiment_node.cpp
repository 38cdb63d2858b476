// experiment_node: runs the pipeline of experiment.launch (see
// include/ntk_sac/ros/experiment_node.h).
#include "ntk_sac/ros/experiment_node.h"

#include "ntk_sac/ros/params.h"

int main(int argc, char** argv) {
  return ntk_sac::ros_nodes::run_node<ntk_sac::ros_nodes::ExperimentNode>(argc, argv,
                                                                          "experiment_node");
}
