<launch>
  <!-- Lockstep throughput through ROS: sim_node + random_agent, which reports env steps/s.
         roslaunch ntk_sac bench_lockstep.launch task:=walker_walk steps:=20000 -->
  <arg name="task" default="cartpole_swingup" doc="task of the simulator (ntk_sac tasks)"/>
  <arg name="steps" default="20000" doc="lockstep environment steps to time"/>
  <node pkg="ntk_sac" type="sim_node" name="sim" ns="bench" output="screen">
    <param name="task" value="$(arg task)"/>
  </node>
  <node pkg="ntk_sac" type="random_agent" name="random_agent" ns="bench" output="screen" required="true">
    <param name="max_steps" value="$(arg steps)"/>
  </node>
</launch>
