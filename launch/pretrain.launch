<launch>
  <!-- The pretraining service. Call it with bags, or replay a bag into its buffer:
         roslaunch ntk_sac pretrain.launch run_dir:=/tmp/run
         rosservice call /pretrain/pretrain_critic "{bags: ['/tmp/run/experience.bag'], output: 'critic.safetensors'}"
       or, with play:=/tmp/run/experience.bag, rosbag play feeds `transition` and a request with no bags uses it. -->
  <arg name="run_dir" default="$(optenv ROS_HOME /tmp)/ntk_sac/pretrain"/>
  <arg name="hidden" default="[1024, 1024]"/>
  <arg name="activation" default="relu"/>
  <arg name="play" default=""/>
  <node pkg="ntk_sac" type="pretrain_node" name="pretrain" output="screen">
    <rosparam command="load" file="$(find ntk_sac)/config/pretrain.yaml"/>
    <param name="output_dir" value="$(arg run_dir)"/>
    <rosparam param="hidden" subst_value="true">$(arg hidden)</rosparam>
    <param name="activation" value="$(arg activation)"/>
  </node>
  <node if="$(eval play != '')" pkg="rosbag" type="play" name="play" args="--delay 2 $(arg play)" output="screen"/>
</launch>
