<!-- Ball in cup (DeepMind Control ball_in_cup equivalent), written for ntk_sac to the figures
     of dm_control's suite/ball_in_cup.xml (masses, joints, geometry and frames at qpos0).
     A cup on sprung x/z slides and a ball tied to it by a 0.3 m string (a limited spatial tendon).
     The ball's body sits at (0, 0, 0.2) as in DMC, so its slide positions (what the task
     randomises and observes) are world coordinates minus (0, 0.2): the init's ball_z in [0.2, 0.5]
     puts the ball at world z 0.4-0.7, mostly above the cup's bottom (z 0.5). -->
<mujoco model="ball_in_cup">
  <option timestep="0.002" integrator="Euler"/>

  <visual>
    <global offwidth="84" offheight="84"/>
    <quality shadowsize="1024" offsamples="0"/>
    <headlight ambient=".4 .4 .4" diffuse=".8 .8 .8" specular=".1 .1 .1"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1=".4 .6 .8" rgb2="0 0 0"
             width="64" height="64"/>
    <texture name="grid" type="2d" builtin="checker" rgb1=".1 .2 .3" rgb2=".2 .3 .4"
             width="64" height="64" mark="edge" markrgb=".2 .3 .4"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>
    <material name="self" rgba=".7 .5 .3 1"/>
    <material name="effector" rgba=".7 .4 .2 1"/>
    <material name="target" rgba=".6 .3 .3 .3"/>
    <material name="decoration" rgba=".3 .5 .7 1"/>
  </asset>

  <default>
    <default class="cup">
      <joint type="slide" damping="3" stiffness="20"/>
      <!-- density 1000 (MuJoCo's default): the five capsules weigh 0.0652 kg, DMC's cup mass -->
      <geom type="capsule" size=".008" material="self"/>
    </default>
  </default>

  <worldbody>
    <light name="light" pos="0 0 2" dir="0 0 -1"/>
    <!-- camera 0 (pixels): 1 m in front, looking 26.6 deg down (y axis (0, 1, 2)/sqrt5) -->
    <camera name="cam0" pos="0 -1 .8" xyaxes="1 0 0 0 1 2"/>
    <camera name="cam1" pos="0 -1 .4" xyaxes="1 0 0 0 0 1"/>
    <geom name="ground" type="plane" size=".6 .2 .1" material="grid"/>
    <body name="cup" pos="0 0 .6" childclass="cup">
      <joint name="cup_x" axis="1 0 0"/>
      <joint name="cup_z" axis="0 0 1"/>
      <!-- a wall, a slanted corner, the bottom, a corner, a wall: open at the top, no lips; the
           interior is 0.084 m wide between the walls' surfaces -->
      <geom name="cup_part_0" fromto="-.05 0 0 -.05 0 -.075"/>
      <geom name="cup_part_1" fromto="-.05 0 -.075 -.025 0 -.1"/>
      <geom name="cup_part_2" fromto="-.025 0 -.1 .025 0 -.1"/>
      <geom name="cup_part_3" fromto=".025 0 -.1 .05 0 -.075"/>
      <geom name="cup_part_4" fromto=".05 0 -.075 .05 0 0"/>
      <site name="cup" pos="0 0 -.108" size=".005"/>
      <!-- group 4: not drawn, as in DMC (the agent sees no target in pixels) -->
      <site name="target" type="box" pos="0 0 -.05" size=".05 .006 .05" material="target"
            group="4"/>
    </body>
    <body name="ball" pos="0 0 .2">
      <joint name="ball_x" type="slide" axis="1 0 0"/>
      <joint name="ball_z" type="slide" axis="0 0 1"/>
      <geom name="ball" type="sphere" size=".025" material="effector"/>
      <site name="ball" size=".005"/>
    </body>
  </worldbody>

  <tendon>
    <spatial name="string" limited="true" range="0 .3" width=".003">
      <site site="ball"/>
      <site site="cup"/>
    </spatial>
  </tendon>

  <actuator>
    <motor name="x" joint="cup_x" gear="5" ctrllimited="true" ctrlrange="-1 1"/>
    <motor name="z" joint="cup_z" gear="5" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
