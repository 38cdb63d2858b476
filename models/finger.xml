<!-- Finger (DeepMind Control finger equivalent), written for ntk_sac to the figures of
     dm_control's suite/finger.xml (masses, joints, contacts, sites and cameras at qpos0).
     A two-link planar finger flicks a free spinner (a hinged body with a tip site 0.13 m out).
     No gravity. Sensors carry every observation. Only the fingertip of the finger collides. -->
<mujoco model="finger">
  <option timestep="0.01" cone="elliptic" iterations="200" gravity="0 0 0"/>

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
    <material name="target" rgba=".6 .3 .3 1"/>
    <material name="decoration" rgba=".3 .5 .7 1"/>
  </asset>

  <default>
    <geom solref=".02 1" solimp="0 .9 .01"/>
    <default class="finger">
      <joint type="hinge" axis="0 -1 0" limited="true" range="-110 110" damping="2.5"/>
      <geom type="capsule" material="self"/>
      <!-- touch volumes: ellipsoids in group 3 (not drawn) -->
      <site type="ellipsoid" size=".025 .03 .025" group="3"/>
    </default>
    <!-- visual cylinders on the hinges that still carry mass (density 1000), as DMC's do -->
    <default class="decoration">
      <geom type="cylinder" material="decoration" contype="0" conaffinity="0"/>
    </default>
  </default>

  <worldbody>
    <light name="light" pos="0 0 2" dir="0 0 -1"/>
    <!-- camera 0 (pixels): 1 m in front, looking 26.6 deg down; camera 1 level -->
    <camera name="cam0" pos="0 -1 .8" xyaxes="1 0 0 0 1 2"/>
    <camera name="cam1" pos="0 -1 .4" xyaxes="1 0 0 0 0 1"/>
    <geom name="ground" type="plane" size=".6 .3 .1" material="grid"/>
    <body name="proximal" pos="-.2 0 .4" childclass="finger">
      <joint name="proximal" ref="-90"/>
      <geom name="proximal_decoration" class="decoration" fromto="0 -.033 0 0 .033 0" size=".034"/>
      <geom name="proximal" fromto="0 0 0 0 0 -.17" size=".03"/>
      <body name="distal" pos="0 0 -.18">
        <joint name="distal"/>
        <!-- visual only: contacts come from the fingertip -->
        <geom name="distal" fromto="0 0 0 0 0 -.16" size=".028" contype="0" conaffinity="0"/>
        <geom name="fingertip" fromto="0 0 -.13 0 0 -.161" size=".03" material="effector"/>
        <!-- touch volumes on either face of the fingertip -->
        <site name="touchtop" pos=".01 0 -.17"/>
        <site name="touchbottom" pos="-.01 0 -.17"/>
      </body>
    </body>
    <body name="spinner" pos=".2 0 .4">
      <joint name="hinge" type="hinge" axis="0 -1 0" damping=".5" frictionloss=".1"/>
      <geom name="spinner_decoration" class="decoration" fromto="0 -.045 0 0 .045 0" size=".02"/>
      <geom name="cap1" type="capsule" pos=".02 0 0" size=".04 .09" material="self"/>
      <geom name="cap2" type="capsule" pos="-.02 0 0" size=".04 .09" material="self"/>
      <site name="tip" type="sphere" pos="0 0 .13" size=".02" material="effector"/>
    </body>
    <site name="target" type="sphere" pos=".2 0 .53" size=".03" material="target"/>
  </worldbody>

  <actuator>
    <motor name="proximal" joint="proximal" gear="30" ctrllimited="true" ctrlrange="-1 1"/>
    <motor name="distal" joint="distal" gear="15" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>

  <sensor>
    <jointpos name="proximal" joint="proximal"/>
    <jointpos name="distal" joint="distal"/>
    <jointvel name="proximal_velocity" joint="proximal"/>
    <jointvel name="distal_velocity" joint="distal"/>
    <jointvel name="hinge_velocity" joint="hinge"/>
    <framepos name="tip" objtype="site" objname="tip"/>
    <framepos name="target" objtype="site" objname="target"/>
    <framepos name="spinner" objtype="xbody" objname="spinner"/>
    <touch name="touchtop" site="touchtop"/>
    <touch name="touchbottom" site="touchbottom"/>
  </sensor>
</mujoco>
