<launch>
  <!-- The pretraining service. Call it with bags, or replay a bag into its buffer:
         roslaunch ntk_sac pretrain.launch run_dir:=/tmp/run
         rosservice call /pretrain/pretrain_critic "{bags: ['/tmp/run/experience.bag'], output: 'critic.safetensors'}"
       or, with play:=/tmp/run/experience.bag, rosbag play feeds `transition` and a request with no bags uses it.
       The replay is lossless: rosbag play waits for pretrain_node's subscription, queues up to
       1000000 messages (its default, 100, drops messages when it runs ahead), as does the node's
       subscriber (buffer_capacity), and stays alive after the bag (keep-alive: a player that exits
       drops what it has not sent yet). Replaying again adds to the buffer (repeated steps are
       dropped and reported): empty it first with `rosservice call /pretrain/clear_buffer`. -->
  <arg name="run_dir" default="$(optenv ROS_HOME /tmp)/ntk_sac/pretrain"
       doc="output_dir: outputs go inside it; relative: from the directory roslaunch was started in"/>
  <arg name="hidden" default="[256, 256]" doc="critic hidden widths when a request gives none (train.launch's)"/>
  <arg name="activation" default="relu" doc="critic activation when a request gives none: relu or tanh"/>
  <arg name="play" default=""
       doc="bag to replay into the buffer (relative: as run_dir); empty (the default, so listed as required): none"/>
  <arg name="play_args" default=""
       doc="more rosbag play options, e.g. --immediate or --rate 10; empty (the default, so listed as required): none"/>
  <!-- Nodes run with cwd ROS_HOME: relative paths are made absolute here against $PWD (the
       directory roslaunch was started in, as the shell sets it), ~/ against $HOME. -->
  <arg name="dir" doc="run_dir made absolute (not settable)"
       value="$(eval str(run_dir) if str(run_dir).startswith('/') else env('HOME') + str(run_dir)[1:] if str(run_dir).startswith('~/') else env('PWD') + '/' + str(run_dir))"/>
  <node pkg="ntk_sac" type="pretrain_node" name="pretrain" output="screen">
    <rosparam command="load" file="$(find ntk_sac)/config/pretrain.yaml"/>
    <param name="output_dir" value="$(arg dir)"/>
    <rosparam param="hidden" subst_value="true">$(arg hidden)</rosparam>
    <param name="activation" value="$(arg activation)"/>
  </node>
  <node if="$(eval play != '')" pkg="rosbag" type="play" name="play" output="screen"
        args="$(eval '--wait-for-subscribers --queue 1000000 --keep-alive ' + str(play_args) + ' ' + (str(play) if str(play).startswith('/') else env('HOME') + str(play)[1:] if str(play).startswith('~/') else env('PWD') + '/' + str(play)))"/>
</launch>
