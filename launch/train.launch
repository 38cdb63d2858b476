<launch>
  <!-- SAC online against sim_node in lockstep: the training loop of `ntk_sac train`, from a
       pretrained critic (critic_init:=file) or the agent's own random one (critic_init empty).
       The run directory $(arg run_dir) is the same as `ntk_sac train`'s (config.yaml, eval.csv,
       train.csv, episodes.csv, checkpoints); launching again on it resumes the run. Any other
       setting of docs/settings.md can be set through config/agent.yaml or a <param> here.
         roslaunch ntk_sac train.launch task:=cartpole_swingup steps:=100000 run_dir:=/tmp/run/sac -->
  <arg name="task" default="cartpole_swingup" doc="task of the simulator (ntk_sac tasks)"/>
  <arg name="seed" default="1" doc="run seed: networks, policy noise, replay sampling, episodes"/>
  <arg name="steps" default="100000" doc="training environment steps"/>
  <arg name="hidden" default="[256, 256]" doc="hidden widths of actor and critic"/>
  <arg name="activation" default="relu" doc="hidden activation of actor and critic: relu or tanh"/>
  <arg name="batch" default="256" doc="transitions per SAC update"/>
  <arg name="eval_every" default="10000" doc="evaluate after the episode reaching each multiple"/>
  <arg name="eval_episodes" default="10" doc="deterministic episodes per evaluation"/>
  <arg name="num_seed_steps" default="5000" doc="uniform random steps before the first update"/>
  <arg name="threads" default="0" doc="GEMM threads; 0: 2 for widths >= 256, else 1"/>
  <arg name="critic_init" default=""
       doc="double critic file to start from (relative: as run_dir); empty (the default, so listed as required): a random one"/>
  <arg name="autostart" default="true" doc="false: wait for ~start or ~load_critic"/>
  <arg name="run_dir" default="$(optenv ROS_HOME /tmp)/ntk_sac/train"
       doc="run directory; a relative path is taken from the directory roslaunch was started in"/>
  <arg name="ns" default="train" doc="namespace of this simulator/agent pair"/>
  <arg name="record" default="true" doc="record episode_stats, train_stats and ntk_stats to a bag"/>
  <arg name="required" default="true" doc="the launch ends when the agent ends"/>
  <arg name="publish_clock" default="true" doc="the simulator publishes /clock"/>
  <arg name="machine" default="localhost" doc="roslaunch machine of the pair's nodes"/>
  <!-- Nodes run with cwd ROS_HOME: relative paths are made absolute here against $PWD (the
       directory roslaunch was started in, as the shell sets it), ~/ against $HOME. -->
  <arg name="out" doc="run_dir made absolute (not settable)"
       value="$(eval str(run_dir) if str(run_dir).startswith('/') else env('HOME') + str(run_dir)[1:] if str(run_dir).startswith('~/') else env('PWD') + '/' + str(run_dir))"/>
  <machine name="localhost" address="localhost"/>
  <group ns="$(arg ns)">
    <node pkg="ntk_sac" type="sim_node" name="sim" output="screen" machine="$(arg machine)">
      <rosparam command="load" file="$(find ntk_sac)/config/sim.yaml"/>
      <param name="task" value="$(arg task)"/>
      <param name="seed" value="$(arg seed)"/>
      <param name="publish_clock" value="$(arg publish_clock)"/>
      <param name="frame_prefix" value="$(arg ns)/"/>
      <param name="auto_reset" value="false"/>  <!-- the agent starts every episode -->
    </node>
    <node pkg="ntk_sac" type="agent_node" name="agent" output="screen" required="$(arg required)"
          machine="$(arg machine)">
      <rosparam command="load" file="$(find ntk_sac)/config/agent.yaml"/>
      <param name="seed" value="$(arg seed)"/>
      <param name="steps" value="$(arg steps)"/>
      <rosparam param="hidden" subst_value="true">$(arg hidden)</rosparam>
      <param name="activation" value="$(arg activation)"/>
      <param name="batch_size" value="$(arg batch)"/>
      <param name="eval_every" value="$(arg eval_every)"/>
      <param name="eval_episodes" value="$(arg eval_episodes)"/>
      <param name="num_seed_steps" value="$(arg num_seed_steps)"/>
      <param name="threads" value="$(arg threads)"/>
      <param name="critic_init"
             value="$(eval str(critic_init) if str(critic_init) == '' or str(critic_init).startswith('/') else env('HOME') + str(critic_init)[1:] if str(critic_init).startswith('~/') else env('PWD') + '/' + str(critic_init))"/>
      <param name="autostart" value="$(arg autostart)"/>
      <param name="out" value="$(arg out)"/>
    </node>
    <!-- Episode and training statistics, closed cleanly at shutdown. -->
    <node if="$(arg record)" pkg="rosbag" type="record" name="record" machine="$(arg machine)"
          launch-prefix="bash -c 'mkdir -p $(arg out) &amp;&amp; exec &quot;$0&quot; &quot;$@&quot;'"
          args="-o $(arg out)/stats episode_stats train_stats ntk_stats"/>
  </group>
</launch>
