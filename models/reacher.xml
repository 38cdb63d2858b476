<!-- Reacher (DeepMind Control reacher equivalent), written for ntk_sac to the figures of
     dm_control's suite/reacher.xml (dynamics, arena walls, cameras).
     A planar two-link arm seen from above; the target geom is moved and resized every episode. -->
<mujoco model="reacher">
  <option timestep="0.02">
    <flag contact="disable"/>
  </option>

  <visual>
    <global offwidth="84" offheight="84"/>
    <quality shadowsize="1024" offsamples="0"/>
    <headlight ambient=".4 .4 .4" diffuse=".8 .8 .8" specular=".1 .1 .1"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1=".1 .2 .3" rgb2=".2 .3 .4"
             width="64" height="64" mark="edge" markrgb=".2 .3 .4"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>
    <material name="self" rgba=".7 .5 .3 1"/>
    <material name="effector" rgba=".7 .4 .2 1"/>
    <material name="target" rgba=".6 .3 .3 1"/>
    <material name="decoration" rgba=".3 .5 .7 1"/>
  </asset>

  <default>
    <joint type="hinge" axis="0 0 1" damping=".01"/>
    <motor gear=".05" ctrllimited="true" ctrlrange="-1 1"/>
  </default>

  <worldbody>
    <light name="light" pos="0 0 1" dir="0 0 -1"/>
    <!-- camera 0: the fixed top-down view used for pixels -->
    <camera name="fixed" pos="0 0 .75"/>
    <!-- camera 1 follows the finger -->
    <camera name="hand" mode="targetbody" target="finger" pos="0 -.6 .6"/>
    <geom name="ground" type="plane" size=".3 .3 .1" material="grid"/>
    <!-- the arena's walls: planes at +-0.3 facing inwards, 0.02 m high -->
    <geom name="wall_nx" type="plane" pos="-.3 0 .02" zaxis="1 0 0" size=".02 .3 .02"
          material="decoration"/>
    <geom name="wall_ny" type="plane" pos="0 -.3 .02" zaxis="0 1 0" size=".3 .02 .02"
          material="decoration"/>
    <geom name="wall_px" type="plane" pos=".3 0 .02" zaxis="-1 0 0" size=".02 .3 .02"
          material="decoration"/>
    <geom name="wall_py" type="plane" pos="0 .3 .02" zaxis="0 -1 0" size=".3 .02 .02"
          material="decoration"/>
    <geom name="root" type="cylinder" fromto="0 0 0 0 0 .02" size=".011" material="decoration"/>
    <body name="arm" pos="0 0 .01">
      <joint name="shoulder"/>
      <geom name="arm" type="capsule" fromto="0 0 0 .12 0 0" size=".01" material="self"/>
      <body name="hand" pos=".12 0 0">
        <joint name="wrist" limited="true" range="-160 160"/>
        <geom name="hand" type="capsule" fromto="0 0 0 .1 0 0" size=".01" material="self"/>
        <body name="finger" pos=".12 0 0">
          <geom name="finger" type="sphere" size=".01" material="effector"/>
        </body>
      </body>
    </body>
    <geom name="target" type="sphere" pos="0 0 .01" size=".05" material="target"/>
  </worldbody>

  <actuator>
    <motor name="shoulder" joint="shoulder"/>
    <motor name="wrist" joint="wrist"/>
  </actuator>
</mujoco>
