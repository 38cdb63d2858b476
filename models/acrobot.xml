<!-- Acrobot (DeepMind Control acrobot equivalent), written for ntk_sac to the figures of
     dm_control's suite/acrobot.xml (dynamics, cameras, drawn sites).
     Two 1 kg links hanging from z = 2, only the elbow actuated; the target is at z = 4. -->
<mujoco model="acrobot">
  <option timestep="0.01" integrator="RK4">
    <flag constraint="disable"/>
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
    <material name="grid" texture="grid" texrepeat="2 2" texuniform="true"/>
    <material name="self" rgba=".7 .5 .3 1"/>
    <material name="target" rgba=".6 .3 .3 .5"/>
    <material name="decoration" rgba=".3 .5 .7 1"/>
  </asset>

  <default>
    <joint type="hinge" axis="0 1 0" damping=".05"/>
    <geom type="capsule" mass="1" material="self"/>
  </default>

  <worldbody>
    <light name="light" pos="0 0 6" dir="0 0 -1"/>
    <!-- camera 0: the fixed side view used for pixels -->
    <camera name="fixed" pos="0 -6 2" zaxis="0 -1 0"/>
    <camera name="lookat" mode="targetbodycom" target="upper_arm" pos="0 -2 3"/>
    <geom name="floor" type="plane" size="3 2 .2" material="grid"/>
    <!-- group 3: not drawn, as in DMC -->
    <site name="target" type="sphere" pos="0 0 4" size=".2" material="target" group="3"/>
    <geom name="support" type="cylinder" fromto="0 .1 2 0 .1 0" size=".03" material="decoration"/>
    <body name="upper_arm" pos="0 0 2">
      <joint name="shoulder"/>
      <geom name="upper_arm" fromto="0 0 0 0 0 1" size=".05"/>
      <body name="lower_arm" pos="0 0 1">
        <joint name="elbow"/>
        <geom name="lower_arm" fromto="0 0 0 0 0 1" size=".049"/>
        <site name="tip" pos="0 0 1" size=".01"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="elbow" joint="elbow" gear="2" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
