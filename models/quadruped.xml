<!-- Quadruped of DeepMind Control's quadruped domain, written for ntk_sac to the figures of
     dm_control's suite/quadruped.xml (masses, joints, contact and equality solver parameters,
     cameras in DMC's order), with what the walk/run tasks strip (walls, ball, terrain,
     rangefinders) left out. Each leg: yaw, pitch, knee, ankle hinges; the coupling tendon is held fixed by an
     equality, and lift/extend tendons are driven by filtered position servos.
     -->
<mujoco model="quadruped">
  <compiler angle="degree"/>
  <option timestep=".005"/>
  <statistic extent="2" center="0 0 .5"/>
  <visual>
    <global offwidth="84" offheight="84"/>
    <quality shadowsize="1024"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1=".4 .6 .8" rgb2="0 0 0" width="64" height="64"/>
    <texture name="grid" type="2d" builtin="checker" rgb1=".1 .2 .3" rgb2=".2 .3 .4" width="128" height="128" mark="edge" markrgb=".2 .3 .4"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance=".2"/>
    <material name="self" rgba=".7 .5 .3 1"/>
    <material name="effector" rgba=".7 .4 .2 1"/>
  </asset>

  <default>
    <!-- DMC's contact softness on every geom, the floor included -->
    <geom solref=".01 1" solimp=".9 .99 .003"/>
    <default class="body">
      <geom type="capsule" size=".08" condim="1" material="self" density="500"/>
      <joint type="hinge" damping="30" armature=".01" limited="true" solimplimit="0 .99 .01"/>
      <default class="hip">
        <default class="yaw">
          <joint axis="0 0 1" range="-50 50"/>
        </default>
        <default class="pitch">
          <joint axis="0 1 0" range="-20 60"/>
        </default>
        <geom fromto="0 0 0 .3 0 .11"/>
      </default>
      <default class="knee">
        <joint axis="0 1 0" range="-60 50"/>
        <geom size=".065" fromto="0 0 0 .25 0 -.25"/>
      </default>
      <default class="ankle">
        <joint axis="0 1 0" range="-45 55"/>
        <geom size=".055" fromto="0 0 0 0 0 -.25"/>
      </default>
      <default class="toe">
        <geom type="sphere" size=".08" material="effector" friction="1.5"/>
        <site type="sphere" size=".084" group="4"/>
      </default>
    </default>
    <default class="coupling">
      <equality solref=".005 .5"/>
    </default>
    <!-- decoration: no contacts, no mass -->
    <default class="eye">
      <geom type="cylinder" size=".05 .05" zaxis="1 0 0" rgba="1 1 1 1" contype="0" conaffinity="0"
            mass="0"/>
    </default>
    <!-- Position servos on tendon length: force = 1000 (act - length), act filtered with tau 0.1 s. -->
    <general ctrllimited="true" gainprm="1000" biastype="affine" biasprm="0 -1000" dyntype="filter" dynprm=".1"/>
    <default class="yaw_act">
      <general ctrlrange="-1 1"/>
    </default>
    <default class="lift_act">
      <general ctrlrange="-1 1.1"/>
    </default>
    <default class="extend_act">
      <general ctrlrange="-.8 .8"/>
    </default>
  </default>

  <worldbody>
    <!-- Half-size 10 (walk); quadruped_run widens it to 100 at load time. -->
    <geom name="floor" type="plane" size="10 10 .5" material="grid"/>
    <body name="torso" childclass="body" pos="0 0 .57">
      <freejoint name="root"/>
      <!-- DMC's camera order: global, x, y, egocentric (pixels from 2, `y`, as DrQ) -->
      <camera name="global" pos="-10 10 10" xyaxes="-1 -1 0 1 -1 2" mode="trackcom"/>
      <camera name="x" pos="-1.7 0 1" xyaxes="0 -1 0 .75 0 1" mode="trackcom"/>
      <camera name="y" pos="0 4 2" xyaxes="-1 0 0 0 -.5 1" mode="trackcom"/>
      <camera name="egocentric" pos=".3 0 .11" xyaxes="0 -1 0 .4 0 1" fovy="60"/>
      <light name="light" pos="0 0 4" mode="trackcom"/>
      <geom name="torso" type="ellipsoid" size=".3 .27 .2" density="1000"/>
      <geom name="eye_r" class="eye" pos=".205 -.07 .1"/>
      <geom name="eye_l" class="eye" pos=".205 .07 .1"/>
      <site name="imu" size=".05" rgba="1 0 0 1" group="4"/>
      <body name="hip_front_left" pos=".2 .2 0" euler="0 0 45" childclass="hip">
        <joint name="yaw_front_left" class="yaw"/>
        <joint name="pitch_front_left" class="pitch"/>
        <geom name="thigh_front_left"/>
        <body name="knee_front_left" pos=".3 0 .11" childclass="knee">
          <joint name="knee_front_left"/>
          <geom name="shin_front_left"/>
          <body name="ankle_front_left" pos=".25 0 -.25" childclass="ankle">
            <joint name="ankle_front_left"/>
            <geom name="foot_front_left"/>
            <body name="toe_front_left" pos="0 0 -.3" childclass="toe">
              <geom name="toe_front_left"/>
              <site name="toe_front_left"/>
            </body>
          </body>
        </body>
      </body>
      <body name="hip_front_right" pos=".2 -.2 0" euler="0 0 -45" childclass="hip">
        <joint name="yaw_front_right" class="yaw"/>
        <joint name="pitch_front_right" class="pitch"/>
        <geom name="thigh_front_right"/>
        <body name="knee_front_right" pos=".3 0 .11" childclass="knee">
          <joint name="knee_front_right"/>
          <geom name="shin_front_right"/>
          <body name="ankle_front_right" pos=".25 0 -.25" childclass="ankle">
            <joint name="ankle_front_right"/>
            <geom name="foot_front_right"/>
            <body name="toe_front_right" pos="0 0 -.3" childclass="toe">
              <geom name="toe_front_right"/>
              <site name="toe_front_right"/>
            </body>
          </body>
        </body>
      </body>
      <body name="hip_back_right" pos="-.2 -.2 0" euler="0 0 -135" childclass="hip">
        <joint name="yaw_back_right" class="yaw"/>
        <joint name="pitch_back_right" class="pitch"/>
        <geom name="thigh_back_right"/>
        <body name="knee_back_right" pos=".3 0 .11" childclass="knee">
          <joint name="knee_back_right"/>
          <geom name="shin_back_right"/>
          <body name="ankle_back_right" pos=".25 0 -.25" childclass="ankle">
            <joint name="ankle_back_right"/>
            <geom name="foot_back_right"/>
            <body name="toe_back_right" pos="0 0 -.3" childclass="toe">
              <geom name="toe_back_right"/>
              <site name="toe_back_right"/>
            </body>
          </body>
        </body>
      </body>
      <body name="hip_back_left" pos="-.2 .2 0" euler="0 0 135" childclass="hip">
        <joint name="yaw_back_left" class="yaw"/>
        <joint name="pitch_back_left" class="pitch"/>
        <geom name="thigh_back_left"/>
        <body name="knee_back_left" pos=".3 0 .11" childclass="knee">
          <joint name="knee_back_left"/>
          <geom name="shin_back_left"/>
          <body name="ankle_back_left" pos=".25 0 -.25" childclass="ankle">
            <joint name="ankle_back_left"/>
            <geom name="foot_back_left"/>
            <body name="toe_back_left" pos="0 0 -.3" childclass="toe">
              <geom name="toe_back_left"/>
              <site name="toe_back_left"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <fixed name="coupling_front_left">
      <joint joint="pitch_front_left" coef=".333"/>
      <joint joint="knee_front_left" coef=".333"/>
      <joint joint="ankle_front_left" coef=".333"/>
    </fixed>
    <fixed name="extend_front_left">
      <joint joint="pitch_front_left" coef=".25"/>
      <joint joint="knee_front_left" coef="-.5"/>
      <joint joint="ankle_front_left" coef=".25"/>
    </fixed>
    <fixed name="lift_front_left">
      <joint joint="pitch_front_left" coef=".5"/>
      <joint joint="ankle_front_left" coef="-.5"/>
    </fixed>
    <fixed name="coupling_front_right">
      <joint joint="pitch_front_right" coef=".333"/>
      <joint joint="knee_front_right" coef=".333"/>
      <joint joint="ankle_front_right" coef=".333"/>
    </fixed>
    <fixed name="extend_front_right">
      <joint joint="pitch_front_right" coef=".25"/>
      <joint joint="knee_front_right" coef="-.5"/>
      <joint joint="ankle_front_right" coef=".25"/>
    </fixed>
    <fixed name="lift_front_right">
      <joint joint="pitch_front_right" coef=".5"/>
      <joint joint="ankle_front_right" coef="-.5"/>
    </fixed>
    <fixed name="coupling_back_right">
      <joint joint="pitch_back_right" coef=".333"/>
      <joint joint="knee_back_right" coef=".333"/>
      <joint joint="ankle_back_right" coef=".333"/>
    </fixed>
    <fixed name="extend_back_right">
      <joint joint="pitch_back_right" coef=".25"/>
      <joint joint="knee_back_right" coef="-.5"/>
      <joint joint="ankle_back_right" coef=".25"/>
    </fixed>
    <fixed name="lift_back_right">
      <joint joint="pitch_back_right" coef=".5"/>
      <joint joint="ankle_back_right" coef="-.5"/>
    </fixed>
    <fixed name="coupling_back_left">
      <joint joint="pitch_back_left" coef=".333"/>
      <joint joint="knee_back_left" coef=".333"/>
      <joint joint="ankle_back_left" coef=".333"/>
    </fixed>
    <fixed name="extend_back_left">
      <joint joint="pitch_back_left" coef=".25"/>
      <joint joint="knee_back_left" coef="-.5"/>
      <joint joint="ankle_back_left" coef=".25"/>
    </fixed>
    <fixed name="lift_back_left">
      <joint joint="pitch_back_left" coef=".5"/>
      <joint joint="ankle_back_left" coef="-.5"/>
    </fixed>
  </tendon>

  <equality>
    <tendon name="coupling_front_left" tendon1="coupling_front_left" class="coupling"/>
    <tendon name="coupling_front_right" tendon1="coupling_front_right" class="coupling"/>
    <tendon name="coupling_back_right" tendon1="coupling_back_right" class="coupling"/>
    <tendon name="coupling_back_left" tendon1="coupling_back_left" class="coupling"/>
  </equality>

  <actuator>
    <general name="yaw_front_left" class="yaw_act" joint="yaw_front_left"/>
    <general name="lift_front_left" class="lift_act" tendon="lift_front_left"/>
    <general name="extend_front_left" class="extend_act" tendon="extend_front_left"/>
    <general name="yaw_front_right" class="yaw_act" joint="yaw_front_right"/>
    <general name="lift_front_right" class="lift_act" tendon="lift_front_right"/>
    <general name="extend_front_right" class="extend_act" tendon="extend_front_right"/>
    <general name="yaw_back_right" class="yaw_act" joint="yaw_back_right"/>
    <general name="lift_back_right" class="lift_act" tendon="lift_back_right"/>
    <general name="extend_back_right" class="extend_act" tendon="extend_back_right"/>
    <general name="yaw_back_left" class="yaw_act" joint="yaw_back_left"/>
    <general name="lift_back_left" class="lift_act" tendon="lift_back_left"/>
    <general name="extend_back_left" class="extend_act" tendon="extend_back_left"/>
  </actuator>

  <sensor>
    <velocimeter name="velocimeter" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <force name="force_toe_front_left" site="toe_front_left"/>
    <force name="force_toe_front_right" site="toe_front_right"/>
    <force name="force_toe_back_right" site="toe_back_right"/>
    <force name="force_toe_back_left" site="toe_back_left"/>
    <torque name="torque_toe_front_left" site="toe_front_left"/>
    <torque name="torque_toe_front_right" site="toe_front_right"/>
    <torque name="torque_toe_back_right" site="toe_back_right"/>
    <torque name="torque_toe_back_left" site="toe_back_left"/>
    <subtreelinvel name="torso_subtreelinvel" body="torso"/>
  </sensor>
</mujoco>
