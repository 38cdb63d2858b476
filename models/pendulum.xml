<!-- Pendulum (DeepMind Control pendulum equivalent), written for ntk_sac to the figures of
     dm_control's suite/pendulum.xml (dynamics and cameras).
     A massless 0.5 m rod with a 1 kg ball; theta = 0 is upright. Torque 1 < m g l = 4.9. -->
<mujoco model="pendulum">
  <option timestep="0.02">
    <flag contact="disable"/>
  </option>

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
    <material name="decoration" rgba=".3 .5 .7 1"/>
  </asset>

  <worldbody>
    <light name="light" pos="0 0 3" dir="0 0 -1"/>
    <!-- camera 0 (pixels): in front, looking 45 deg down at the pendulum; camera 1 tracks it -->
    <camera name="fixed" pos="0 -1.5 2" xyaxes="1 0 0 0 1 1"/>
    <camera name="lookat" mode="targetbodycom" target="pole" pos="0 -2 1"/>
    <geom name="floor" type="plane" size="2 1 .2" material="grid"/>
    <geom name="support" type="cylinder" fromto="0 .05 0 0 .05 .6" size=".015" material="decoration"/>
    <body name="pole" pos="0 0 .6">
      <joint name="hinge" type="hinge" axis="0 1 0" damping="0.1"/>
      <geom name="base" type="cylinder" fromto="0 -.02 0 0 .02 0" size=".021" mass="0"
            material="decoration"/>
      <geom name="pole" type="capsule" fromto="0 0 0 0 0 .5" size=".02" mass="0" material="self"/>
      <!-- the ball lives in the pole's body: the rod is rigid, so this is the same physics as a
           welded child body -->
      <geom name="mass" type="sphere" pos="0 0 .5" size=".05" mass="1" material="effector"/>
    </body>
  </worldbody>

  <actuator>
    <motor name="torque" joint="hinge" gear="1" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
