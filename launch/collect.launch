<launch>
  <!-- Collect experience: N episodes of a uniform random policy on sim_node, recorded with
       rosbag record into $(arg run_dir)/experience_<stamp>.bag (outside the package). The launch
       ends when the episodes are done (sim_node is required); rosbag then gets SIGINT and closes
       the bag cleanly.
       roslaunch ntk_sac collect.launch task:=cartpole_swingup episodes:=100 run_dir:=/tmp/run -->
  <arg name="task" default="cartpole_swingup" doc="task of the simulator (ntk_sac tasks)"/>
  <arg name="seed" default="1" doc="seed of the episodes and of the random policy"/>
  <arg name="max_rate" default="1000" doc="steps/s cap, what rosbag record keeps up with (config/sim.yaml)"/>
  <arg name="episodes" default="100" doc="random-policy episodes to record"/>
  <arg name="run_dir" default="$(optenv ROS_HOME /tmp)/ntk_sac/collect"
       doc="directory of experience_&lt;stamp&gt;.bag; relative: from the directory roslaunch was started in"/>
  <arg name="ns" default="collect" doc="namespace of the simulator, the random agent and the recorder"/>
  <!-- Nodes run with cwd ROS_HOME: a relative run_dir is made absolute here against $PWD (the
       directory roslaunch was started in, as the shell sets it), ~/ against $HOME. -->
  <arg name="dir" doc="run_dir made absolute (not settable)"
       value="$(eval str(run_dir) if str(run_dir).startswith('/') else env('HOME') + str(run_dir)[1:] if str(run_dir).startswith('~/') else env('PWD') + '/' + str(run_dir))"/>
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
          launch-prefix="bash -c 'mkdir -p $(arg dir) &amp;&amp; exec &quot;$0&quot; &quot;$@&quot;'"
          args="-o $(arg dir)/experience transition"/>
  </group>
</launch>
