<launch>
  <!-- Collect experience: N episodes of a uniform random policy on sim_node, recorded with
       rosbag record into $(arg run_dir)/experience_<stamp>.bag (outside the package). The launch
       ends when the episodes are done (sim_node is required); rosbag then gets SIGINT and closes
       the bag cleanly.
       roslaunch ntk_sac collect.launch task:=cartpole_swingup episodes:=100 run_dir:=/tmp/run -->
  <arg name="task" default="cartpole_swingup"/>
  <arg name="seed" default="0"/>
  <arg name="max_rate" default="1000"/>  <!-- collection steps/s cap, see config/sim.yaml -->
  <arg name="episodes" default="100"/>
  <arg name="run_dir" default="$(optenv ROS_HOME /tmp)/ntk_sac/collect"/>
  <arg name="ns" default="collect"/>
  <group ns="$(arg ns)">
    <node pkg="ntk_sac" type="sim_node" name="sim" required="true" output="screen">
      <rosparam command="load" file="$(find ntk_sac)/config/sim.yaml"/>
      <param name="task" value="$(arg task)"/>
      <param name="seed" value="$(arg seed)"/>
      <param name="max_episodes" value="$(arg episodes)"/>
      <param name="wait_for_subscribers" value="1"/>  <!-- rosbag record -->
      <param name="publish_clock" value="false"/>
      <param name="publish_tf" value="false"/>
      <param name="max_rate" value="$(arg max_rate)"/>  <!-- what rosbag record keeps up with -->
    </node>
    <node pkg="ntk_sac" type="random_agent" name="random_agent" output="screen">
      <rosparam command="load" file="$(find ntk_sac)/config/random_agent.yaml"/>
      <param name="seed" value="$(arg seed)"/>
    </node>
    <!-- The run directory is created first (bash -c mkdir -p ...; exec record ...). -->
    <node pkg="rosbag" type="record" name="record" output="screen"
          launch-prefix="bash -c 'mkdir -p $(arg run_dir) &amp;&amp; exec &quot;$0&quot; &quot;$@&quot;'"
          args="-o $(arg run_dir)/experience transition"/>
  </group>
</launch>
