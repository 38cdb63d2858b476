<launch>
  <!-- SAC online against sim_node in lockstep, from a pretrained critic (critic_init:=file) or a
       random one (critic_init empty). Curves and checkpoints go to $(arg run_dir).
         roslaunch ntk_sac train.launch task:=cartpole_swingup steps:=100000 run_dir:=/tmp/run/sac -->
  <arg name="task" default="cartpole_swingup"/>
  <arg name="seed" default="1"/>
  <arg name="steps" default="100000"/>
  <arg name="hidden" default="[256, 256]"/>
  <arg name="batch" default="256"/>
  <arg name="eval_every" default="10000"/>
  <arg name="eval_episodes" default="10"/>
  <arg name="num_seed_steps" default="5000"/>
  <arg name="threads" default="0"/>  <!-- GEMM threads; 0: config/agent.yaml's rule -->
  <arg name="critic_init" default=""/>
  <arg name="autostart" default="true"/>
  <arg name="run_dir" default="$(optenv ROS_HOME /tmp)/ntk_sac/train"/>
  <arg name="ns" default="train"/>
  <arg name="record" default="true"/>
  <arg name="required" default="true"/>
  <arg name="publish_clock" default="true"/>
  <group ns="$(arg ns)">
    <node pkg="ntk_sac" type="sim_node" name="sim" output="screen">
      <rosparam command="load" file="$(find ntk_sac)/config/sim.yaml"/>
      <param name="task" value="$(arg task)"/>
      <param name="seed" value="$(arg seed)"/>
      <param name="publish_clock" value="$(arg publish_clock)"/>
      <param name="frame_prefix" value="$(arg ns)/"/>
    </node>
    <node pkg="ntk_sac" type="agent_node" name="agent" output="screen" required="$(arg required)">
      <rosparam command="load" file="$(find ntk_sac)/config/agent.yaml"/>
      <param name="seed" value="$(arg seed)"/>
      <param name="steps" value="$(arg steps)"/>
      <rosparam param="hidden" subst_value="true">$(arg hidden)</rosparam>
      <param name="batch_size" value="$(arg batch)"/>
      <param name="eval_every" value="$(arg eval_every)"/>
      <param name="eval_episodes" value="$(arg eval_episodes)"/>
      <param name="num_seed_steps" value="$(arg num_seed_steps)"/>
      <param name="threads" value="$(arg threads)"/>
      <param name="critic_init" value="$(arg critic_init)"/>
      <param name="autostart" value="$(arg autostart)"/>
      <param name="out_dir" value="$(arg run_dir)"/>
    </node>
    <!-- Episode and training statistics, closed cleanly at shutdown. -->
    <node if="$(arg record)" pkg="rosbag" type="record" name="record"
          launch-prefix="bash -c 'mkdir -p $(arg run_dir) &amp;&amp; exec &quot;$0&quot; &quot;$@&quot;'"
          args="-o $(arg run_dir)/stats episode_stats train_stats"/>
  </group>
</launch>
