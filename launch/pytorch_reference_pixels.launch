<launch>
  <!-- The PyTorch SAC+AE reference learner (scripts/pytorch_sac_ae_agent.py, pytorch_sac_ae's
       semantics) on ntk_sac's sim_node camera in lockstep, to compare with `ntk_sac train
       pixels` on the same task:
         roslaunch ntk_sac pytorch_reference_pixels.launch task:=cartpole_swingup action_repeat:=8 \
             steps:=12500 seed:=1 out:=/tmp/torch_pixels_s1
       Steps are agent steps (frames): 12500 at action repeat 8 are 100k environment steps.
       OUT/eval.csv has the columns of `ntk_sac train`. Needs python3-torch, which
       scripts/install_deps.sh installs with its bench option. -->
  <arg name="task" default="cartpole_swingup" doc="task of the simulator (ntk_sac tasks)"/>
  <arg name="action_repeat" default="8" doc="control steps per frame (PlaNet's: config/tasks/TASK.yaml pixels.action_repeat)"/>
  <arg name="seed" default="1" doc="seed of the networks, the policy noise and the episodes"/>
  <arg name="steps" default="12500" doc="training agent steps (frames)"/>
  <arg name="num_seed_steps" default="1000" doc="first steps with uniform random actions; at this step, as many updates"/>
  <arg name="image_size" default="84" doc="square rgb8 frames of this many pixels a side"/>
  <arg name="frame_stack" default="3" doc="frames stacked along the channels per observation"/>
  <arg name="hidden" default="[1024, 1024]" doc="hidden widths of the actor trunk and of each Q head"/>
  <arg name="feature_dim" default="50" doc="the encoder's output features"/>
  <arg name="batch" default="128" doc="transitions per update"/>
  <arg name="eval_every" default="1250" doc="evaluate after the episode in which the step count passes a multiple of this"/>
  <arg name="eval_episodes" default="10" doc="deterministic episodes per evaluation"/>
  <arg name="progress_seconds" default="60" doc="seconds between progress lines (step, updates/s); 0: none"/>
  <arg name="threads" default="2" doc="torch threads"/>
  <arg name="resend_period" default="10" doc="sim_node's wait in wall seconds before it resends an unanswered observation (also the first, sent before the agent listens): SAC+AE takes seconds a step on a CPU, and at sim.yaml's 1 s nearly every observation would be resent and the resend answered with a stale action"/>
  <arg name="out" default="$(optenv ROS_HOME /tmp)/ntk_sac/pytorch_reference_pixels"
       doc="output directory (eval.csv, resume.pt, replay/; a run there is resumed); relative: from the directory roslaunch was started in"/>
  <!-- Nodes run with cwd ROS_HOME: a relative out is made absolute here against $PWD (the
       directory roslaunch was started in, as the shell sets it), ~/ against $HOME. -->
  <arg name="dir" doc="out made absolute (not settable)"
       value="$(eval str(out) if str(out).startswith('/') else env('HOME') + str(out)[1:] if str(out).startswith('~/') else env('PWD') + '/' + str(out))"/>

  <node pkg="ntk_sac" type="sim_node" name="sim" output="screen">
    <rosparam command="load" file="$(find ntk_sac)/config/sim.yaml"/>
    <param name="task" value="$(arg task)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="action_repeat" value="$(arg action_repeat)"/>
    <param name="image_width" value="$(arg image_size)"/>
    <param name="image_height" value="$(arg image_size)"/>
    <param name="publish_tf" value="false"/>
    <param name="resend_period" value="$(arg resend_period)"/>
  </node>
  <node pkg="ntk_sac" type="pytorch_sac_ae_agent.py" name="agent" output="screen" required="true">
    <param name="seed" value="$(arg seed)"/>
    <param name="steps" value="$(arg steps)"/>
    <param name="num_seed_steps" value="$(arg num_seed_steps)"/>
    <param name="image_size" value="$(arg image_size)"/>
    <param name="frame_stack" value="$(arg frame_stack)"/>
    <rosparam param="hidden" subst_value="true">$(arg hidden)</rosparam>
    <param name="feature_dim" value="$(arg feature_dim)"/>
    <param name="batch" value="$(arg batch)"/>
    <param name="eval_every" value="$(arg eval_every)"/>
    <param name="eval_episodes" value="$(arg eval_episodes)"/>
    <param name="threads" value="$(arg threads)"/>
    <param name="progress_seconds" value="$(arg progress_seconds)"/>
    <param name="out" value="$(arg dir)"/>
  </node>
</launch>
