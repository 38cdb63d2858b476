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
       machines, copy an include per machine with its own machine value. -->
  <!-- GEMM threads per agent: the agents train side by side, one core each -->
  <arg name="threads" default="1"/>
  <arg name="task" default="cartpole_swingup"/>
  <arg name="steps" default="20000"/>
  <arg name="hidden" default="[256, 256]"/>
  <arg name="run_dir" default="$(optenv ROS_HOME /tmp)/ntk_sac/multi_seed"/>
  <arg name="critic_init" default=""/>
  <arg name="machine" default="localhost" doc="roslaunch machine of both pairs (declare it above)"/>

  <include file="$(find ntk_sac)/launch/train.launch">
    <arg name="threads" value="$(arg threads)"/>
    <arg name="machine" value="$(arg machine)"/>
    <arg name="ns" value="seed1"/>
    <arg name="seed" value="1"/>
    <arg name="task" value="$(arg task)"/>
    <arg name="steps" value="$(arg steps)"/>
    <arg name="hidden" value="$(arg hidden)"/>
    <arg name="critic_init" value="$(arg critic_init)"/>
    <arg name="run_dir" value="$(arg run_dir)/seed1"/>
    <arg name="required" value="false"/>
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
    <arg name="critic_init" value="$(arg critic_init)"/>
    <arg name="run_dir" value="$(arg run_dir)/seed2"/>
    <arg name="required" value="false"/>
    <arg name="publish_clock" value="false"/>
  </include>
</launch>
