<launch>
  <!-- The PyTorch reference learner (scripts/pytorch_sac_agent.py, pytorch_sac's semantics) on
       ntk_sac's sim_node in lockstep, to compare with `ntk_sac train` on the same task:
         roslaunch ntk_sac pytorch_reference.launch task:=cartpole_balance steps:=30000 seed:=1 \
             out:=/tmp/torch_balance_s1
       OUT/eval.csv has the columns of `ntk_sac train`. As there, a budget that ends inside an
       episode cuts it (the agent resets the simulator) and evaluates. Needs python3-torch, which
       scripts/install_deps.sh installs with its bench option. -->
  <arg name="task" default="cartpole_balance" doc="task of the simulator (ntk_sac tasks)"/>
  <arg name="seed" default="1" doc="seed of the networks, the policy noise and the episodes"/>
  <arg name="steps" default="30000" doc="training environment steps"/>
  <arg name="num_seed_steps" default="5000" doc="first steps with uniform random actions, before any update"/>
  <arg name="hidden" default="[256, 256]" doc="hidden widths of actor and critic"/>
  <arg name="batch" default="256" doc="transitions per SAC update"/>
  <arg name="eval_every" default="5000" doc="evaluate every this many training steps"/>
  <arg name="eval_episodes" default="10" doc="deterministic episodes per evaluation"/>
  <arg name="progress_seconds" default="60" doc="seconds between progress lines (step, updates/s); 0: none"/>
  <arg name="threads" default="1" doc="torch threads"/>
  <arg name="out" default="$(optenv ROS_HOME /tmp)/ntk_sac/pytorch_reference"
       doc="output directory (eval.csv, resume.pt, replay/; a run there is resumed); relative: from the directory roslaunch was started in"/>
  <!-- Nodes run with cwd ROS_HOME: a relative out is made absolute here against $PWD (the
       directory roslaunch was started in, as the shell sets it), ~/ against $HOME. -->
  <arg name="dir" doc="out made absolute (not settable)"
       value="$(eval str(out) if str(out).startswith('/') else env('HOME') + str(out)[1:] if str(out).startswith('~/') else env('PWD') + '/' + str(out))"/>

  <node pkg="ntk_sac" type="sim_node" name="sim" output="screen">
    <rosparam command="load" file="$(find ntk_sac)/config/sim.yaml"/>
    <param name="task" value="$(arg task)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="publish_tf" value="false"/>
  </node>
  <node pkg="ntk_sac" type="pytorch_sac_agent.py" name="agent" output="screen" required="true">
    <param name="seed" value="$(arg seed)"/>
    <param name="steps" value="$(arg steps)"/>
    <param name="num_seed_steps" value="$(arg num_seed_steps)"/>
    <rosparam param="hidden" subst_value="true">$(arg hidden)</rosparam>
    <param name="batch" value="$(arg batch)"/>
    <param name="eval_every" value="$(arg eval_every)"/>
    <param name="eval_episodes" value="$(arg eval_episodes)"/>
    <param name="threads" value="$(arg threads)"/>
    <param name="progress_seconds" value="$(arg progress_seconds)"/>
    <param name="out" value="$(arg dir)"/>
  </node>
</launch>
