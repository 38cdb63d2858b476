<launch>
  <!-- The whole pipeline in one roslaunch (the paper's experiment, small by default: the README's
       main job, a few minutes on 2 cores):
       1. collect: `episodes` random-policy episodes on sim_node (ns collect), recorded to
          $(arg run_dir)/experience_<stamp>.bag and buffered by the pretraining node; once they are
          done experiment_node stops that recorder, which closes the bag;
       2. pretrain: experiment_node writes the initial critic critic_init.safetensors (seed, hidden)
          and calls /pretrain/pretrain_critic from it on the buffered transitions (task presets fill
          the zeros) -> pretrained_critic.safetensors and the NTK heatmaps (head 1, 64 pairs)
          before | after, ntk_before_after.png;
       3. train: SAC from the pretrained critic (ns pretrained) and from critic_init.safetensors, the
          same critic before pretraining (ns random), side by side, each with its own sim_node;
          curves in sac_pretrained/eval.csv and sac_random/eval.csv, the critic each run started
          from in sac_*/critic_init.safetensors, episode/training statistics bags next to them;
       4. experiment_node stops the statistics recorders (their bags close), writes summary.yaml
          (NTK metrics before/after, final evaluations, the bags) and ends the launch.
         roslaunch ntk_sac experiment.launch run_dir:=/tmp/ntk_run steps:=20000 -->
  <arg name="threads" default="1" doc="GEMM threads per agent (the agents train side by side, one core each)"/>
  <arg name="task" default="cartpole_swingup" doc="task of every simulator (ntk_sac tasks)"/>
  <arg name="seed" default="1" doc="seed of the collection, the initial critic, the pretraining and both runs"/>
  <arg name="max_rate" default="1000" doc="collection steps/s cap, what rosbag record keeps up with (config/sim.yaml)"/>
  <arg name="episodes" default="20" doc="random-policy episodes collected for pretraining"/>
  <arg name="hidden" default="[256, 256]" doc="hidden widths of actor and critic (and of the pretrained critic)"/>
  <arg name="activation" default="tanh" doc="hidden activation of actor and critic: relu or tanh (tanh: the kernel the default pretraining visibly conditions, docs/results/main_job.md)"/>
  <arg name="batch" default="256" doc="transitions per SAC update"/>
  <arg name="steps" default="15000" doc="training environment steps per run"/>
  <arg name="num_seed_steps" default="5000" doc="uniform random steps before the first update"/>
  <arg name="eval_every" default="2500" doc="evaluate after the episode reaching each multiple"/>
  <arg name="eval_episodes" default="5" doc="deterministic episodes per evaluation"/>
  <arg name="pretrain_epochs" default="100" doc="pretraining epochs; 0: the task preset (100)"/>
  <arg name="pretrain_batch" default="0" doc="pretraining batch; 0: the task preset (1024)"/>
  <!-- Table A.1's lambda (1e-6) diverges within a few steps (docs/pretraining.md) -->
  <arg name="pretrain_lr" default="1.0e-8" doc="pretraining learning rate; 0: the task preset (1e-6, which diverges)"/>
  <arg name="run_dir" default="$(optenv ROS_HOME /tmp)/ntk_sac/experiment"
       doc="run directory of the whole experiment; relative: from the directory roslaunch was started in"/>
  <arg name="required" default="true" doc="the launch ends when experiment_node ends (false: for a rostest, which ends it)"/>
  <!-- Nodes run with cwd ROS_HOME: a relative run_dir is made absolute here against $PWD (the
       directory roslaunch was started in, as the shell sets it), ~/ against $HOME. -->
  <arg name="dir" doc="run_dir made absolute (not settable)"
       value="$(eval str(run_dir) if str(run_dir).startswith('/') else env('HOME') + str(run_dir)[1:] if str(run_dir).startswith('~/') else env('PWD') + '/' + str(run_dir))"/>

  <group ns="collect">
    <node pkg="ntk_sac" type="sim_node" name="sim" output="screen">
      <rosparam command="load" file="$(find ntk_sac)/config/sim.yaml"/>
      <param name="task" value="$(arg task)"/>
      <param name="seed" value="$(arg seed)"/>
      <param name="max_episodes" value="$(arg episodes)"/>
      <param name="shutdown_when_done" value="false"/>
      <param name="wait_for_subscribers" value="2"/>  <!-- rosbag record and pretrain_node -->
      <param name="publish_clock" value="false"/>
      <param name="publish_tf" value="false"/>
      <param name="max_rate" value="$(arg max_rate)"/>  <!-- what rosbag record keeps up with -->
    </node>
    <node pkg="ntk_sac" type="random_agent" name="random_agent" output="screen">
      <param name="seed" value="$(arg seed)"/>
    </node>
    <node pkg="rosbag" type="record" name="record"
          launch-prefix="bash -c 'mkdir -p $(arg dir) &amp;&amp; exec &quot;$0&quot; &quot;$@&quot;'"
          args="-o $(arg dir)/experience transition"/>
  </group>

  <node pkg="ntk_sac" type="pretrain_node" name="pretrain" output="screen">
    <rosparam command="load" file="$(find ntk_sac)/config/pretrain.yaml"/>
    <param name="output_dir" value="$(arg dir)"/>
    <rosparam param="hidden" subst_value="true">$(arg hidden)</rosparam>
    <param name="activation" value="$(arg activation)"/>
    <remap from="transition" to="collect/transition"/>
  </node>

  <include file="$(find ntk_sac)/launch/train.launch">
    <arg name="threads" value="$(arg threads)"/>
    <arg name="ns" value="pretrained"/>
    <arg name="task" value="$(arg task)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="steps" value="$(arg steps)"/>
    <arg name="hidden" value="$(arg hidden)"/>
    <arg name="activation" value="$(arg activation)"/>
    <arg name="batch" value="$(arg batch)"/>
    <arg name="num_seed_steps" value="$(arg num_seed_steps)"/>
    <arg name="eval_every" value="$(arg eval_every)"/>
    <arg name="eval_episodes" value="$(arg eval_episodes)"/>
    <arg name="autostart" value="false"/>  <!-- starts when experiment_node loads the critic -->
    <arg name="run_dir" value="$(arg dir)/sac_pretrained"/>
    <arg name="required" value="false"/>
    <arg name="publish_clock" value="false"/>
  </include>
  <include file="$(find ntk_sac)/launch/train.launch">
    <arg name="threads" value="$(arg threads)"/>
    <arg name="ns" value="random"/>
    <arg name="task" value="$(arg task)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="steps" value="$(arg steps)"/>
    <arg name="hidden" value="$(arg hidden)"/>
    <arg name="activation" value="$(arg activation)"/>
    <arg name="batch" value="$(arg batch)"/>
    <arg name="num_seed_steps" value="$(arg num_seed_steps)"/>
    <arg name="eval_every" value="$(arg eval_every)"/>
    <arg name="eval_episodes" value="$(arg eval_episodes)"/>
    <arg name="autostart" value="false"/>  <!-- starts when experiment_node loads critic_init -->
    <arg name="run_dir" value="$(arg dir)/sac_random"/>
    <arg name="required" value="false"/>
    <arg name="publish_clock" value="false"/>
  </include>

  <node pkg="ntk_sac" type="experiment_node" name="experiment" output="screen" required="$(arg required)">
    <rosparam command="load" file="$(find ntk_sac)/config/experiment.yaml"/>
    <param name="run_dir" value="$(arg dir)"/>
    <param name="task" value="$(arg task)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="epochs" value="$(arg pretrain_epochs)"/>
    <param name="batch" value="$(arg pretrain_batch)"/>
    <param name="lr" value="$(arg pretrain_lr)"/>
    <rosparam param="hidden" subst_value="true">$(arg hidden)</rosparam>
    <param name="activation" value="$(arg activation)"/>
    <param name="stop_recorders" value="true"/>  <!-- closes each bag once its part is done -->
  </node>
</launch>
