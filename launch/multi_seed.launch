<launch>
  <!-- Several simulator/agent pairs in namespaces (seeds in parallel), one roslaunch. Each pair
       lives in its own namespace (seed1/, seed2/, ...): topics, services and tf frames
       (frame_prefix seedN/) do not collide; only one simulator may publish /clock, so none does.

       Multi-machine: declare a machine here and launch with machine:=<its name>; both pairs'
       nodes then run there (train.launch's machine argument). Every machine needs this package
       built, the same ROS_MASTER_URI, and ROS_HOSTNAME set to a name the others resolve;
       roslaunch starts the remote nodes over ssh (keys in known_hosts, env-loader a script that
       sources the remote workspace's devel/setup.bash and exports ROS_HOSTNAME):
         <machine name="worker1" address="worker1.local" user="ros"
                  env-loader="/home/ros/ws/devel/env.sh"/>
       With machine:=localhost (the default) everything runs here. To spread seeds over several
       machines, copy an include per machine with its own machine value (and add its agent and
       run directory to wait_for_agents).

       The launch ends by itself when both agents have ended (wait_for_agents, required), with
       every statistics bag closed. -->
  <arg name="threads" default="1" doc="GEMM threads per agent (the agents train side by side, one core each)"/>
  <arg name="task" default="cartpole_swingup" doc="task of the simulators (ntk_sac tasks)"/>
  <arg name="steps" default="20000" doc="training environment steps per agent"/>
  <arg name="hidden" default="[256, 256]" doc="hidden widths of actor and critic"/>
  <arg name="activation" default="relu" doc="hidden activation of actor and critic: relu or tanh"/>
  <arg name="batch" default="256" doc="transitions per SAC update"/>
  <arg name="num_seed_steps" default="5000" doc="uniform random steps before the first update"/>
  <arg name="eval_every" default="10000" doc="evaluate after the episode reaching each multiple"/>
  <arg name="eval_episodes" default="10" doc="deterministic episodes per evaluation"/>
  <arg name="run_dir" default="$(optenv ROS_HOME /tmp)/ntk_sac/multi_seed"
       doc="parent of the run directories seed1/, seed2/; relative: from the directory roslaunch was started in"/>
  <arg name="critic_init" default=""
       doc="double critic file both agents start from (relative: as run_dir); empty (the default, so listed as required): random ones"/>
  <arg name="machine" default="localhost" doc="roslaunch machine of both pairs (declare it above)"/>
  <!-- Nodes run with cwd ROS_HOME: a relative run_dir is made absolute here against $PWD (the
       directory roslaunch was started in, as the shell sets it), ~/ against $HOME. -->
  <arg name="dir" doc="run_dir made absolute (not settable)"
       value="$(eval str(run_dir) if str(run_dir).startswith('/') else env('HOME') + str(run_dir)[1:] if str(run_dir).startswith('~/') else env('PWD') + '/' + str(run_dir))"/>

  <include file="$(find ntk_sac)/launch/train.launch">
    <arg name="threads" value="$(arg threads)"/>
    <arg name="machine" value="$(arg machine)"/>
    <arg name="ns" value="seed1"/>
    <arg name="seed" value="1"/>
    <arg name="task" value="$(arg task)"/>
    <arg name="steps" value="$(arg steps)"/>
    <arg name="hidden" value="$(arg hidden)"/>
    <arg name="activation" value="$(arg activation)"/>
    <arg name="batch" value="$(arg batch)"/>
    <arg name="num_seed_steps" value="$(arg num_seed_steps)"/>
    <arg name="eval_every" value="$(arg eval_every)"/>
    <arg name="eval_episodes" value="$(arg eval_episodes)"/>
    <arg name="critic_init" value="$(arg critic_init)"/>
    <arg name="run_dir" value="$(arg dir)/seed1"/>
    <arg name="required" value="false"/>  <!-- the launch ends through wait_for_agents -->
    <arg name="publish_clock" value="false"/>
  </include>
  <include file="$(find ntk_sac)/launch/train.launch">
    <arg name="threads" value="$(arg threads)"/>
    <arg name="machine" value="$(arg machine)"/>
    <arg name="ns" value="seed2"/>
    <arg name="seed" value="2"/>
    <arg name="task" value="$(arg task)"/>
    <arg name="steps" value="$(arg steps)"/>
    <arg name="hidden" value="$(arg hidden)"/>
    <arg name="activation" value="$(arg activation)"/>
    <arg name="batch" value="$(arg batch)"/>
    <arg name="num_seed_steps" value="$(arg num_seed_steps)"/>
    <arg name="eval_every" value="$(arg eval_every)"/>
    <arg name="eval_episodes" value="$(arg eval_episodes)"/>
    <arg name="critic_init" value="$(arg critic_init)"/>
    <arg name="run_dir" value="$(arg dir)/seed2"/>
    <arg name="required" value="false"/>  <!-- the launch ends through wait_for_agents -->
    <arg name="publish_clock" value="false"/>
  </include>

  <!-- Neither agent is required (one ending must not stop the other): this node ends the launch
       once both have ended, and roslaunch's SIGINT then closes the statistics bags. -->
  <node pkg="ntk_sac" type="wait_for_agents.py" name="wait_for_agents" output="screen" required="true">
    <rosparam param="agents">[seed1/agent, seed2/agent]</rosparam>
    <rosparam param="run_dirs" subst_value="true">["$(arg dir)/seed1", "$(arg dir)/seed2"]</rosparam>
  </node>
</launch>
