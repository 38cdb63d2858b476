<?xml version="1.0"?>
<package format="3">
  <name>ntk_sac</name>
  <version>0.1.0</version>
  <description>
    Unsupervised NTK-conditioning pretraining of SAC critics (Algorithm 1 of "Unsupervised
    pretraining for neural value approximation"), SAC with pytorch_sac's semantics, DeepMind
    Control tasks re-created in MuJoCo 2.2, and ROS nodes for lockstep simulation, online training,
    critic pretraining as a service and rosbag experience logging.
  </description>
  <maintainer email="ntk_sac@example.org">ntk_sac developers</maintainer>
  <license>MIT</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>roscpp</depend>
  <depend>rosbag</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_msgs</depend>
  <depend>eigen</depend>
  <depend>mujoco</depend>
  <depend>libpng-dev</depend>
  <depend>nlohmann-json-dev</depend>
  <depend>yaml-cpp</depend>
  <depend>libcli11-dev</depend>
  <depend>libdnnl-dev</depend>
  <depend>libegl</depend>

  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>
  <exec_depend>rospy</exec_depend>

  <test_depend>rostest</test_depend>
  <test_depend>gtest</test_depend>
  <test_depend>benchmark</test_depend>
</package>
