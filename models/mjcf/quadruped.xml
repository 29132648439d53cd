<!-- Quadruped for dodont: the DMC quadruped's bodies, masses, joints, tendons, servos and sensors,
     written from the facts in docs/facts/metra-dmc.md §2.4 (DMC quadruped.xml as compiled
     by MuJoCo 2.2.2; walls, ball, terrain and rangefinders removed as DMC's walk/run tasks do).
     Physics 0.005 s, control 0.02 s (4 sub-steps, DMC §2.1); the env adds action repeat 2. -->
<mujoco model="quadruped">
  <compiler angle="degree" inertiafromgeom="true"/>
  <!-- DMC §2.1: Euler, Newton, pyramidal cones, 100 iterations, gravity -9.81. -->
  <option timestep="0.005" gravity="0 0 -9.81" integrator="Euler" solver="Newton" cone="pyramidal"
          iterations="100"/>

  <!-- Cheap offscreen rendering (docs/facts/mujoco-rendering.md §2.3). -->
  <visual>
    <global offwidth="256" offheight="256"/>
    <quality shadowsize="512" offsamples="0"/>
  </visual>

  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0 0 0"
             width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.1 0.2 0.3" rgb2="0.2 0.3 0.4"
             width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0"/>
    <material name="self" rgba="0.7 0.5 0.3 1"/>
    <material name="eye" rgba="0.1 0.1 0.1 1"/>
  </asset>

  <default>
    <!-- DMC global geom contact parameters. -->
    <geom solimp="0.9 0.99 0.003" solref="0.01 1"/>
    <!-- DMC class "body": capsules, condim 1, density 500; hinges with damping 30, armature .01,
         limited, solimplimit (0 .99 .01). -->
    <default class="body">
      <geom type="capsule" condim="1" density="500" material="self"/>
      <joint type="hinge" damping="30" armature="0.01" limited="true" solimplimit="0 0.99 0.01"/>
      <!-- Toes: spheres of radius .08 with friction 1.5 (the contact with the floor takes the
           larger condim, 3, and friction, 1.5); the site carries the force/torque sensors. -->
      <default class="toe">
        <geom type="sphere" size="0.08" friction="1.5"/>
        <site type="sphere" size="0.084" rgba="1 0 0 0"/>
      </default>
    </default>
    <!-- DMC actuators: filter dynamics (tau .1 s), then force = 1000 act - 1000 length, i.e. a
         position servo with kp = 1000 on the joint angle or tendon length; gear 1. -->
    <general dyntype="filter" dynprm="0.1" gainprm="1000" biastype="affine" biasprm="0 -1000 0"
             ctrllimited="true"/>
    <default class="yaw">
      <general ctrlrange="-1 1"/>
    </default>
    <default class="lift">
      <general ctrlrange="-1 1.1"/>
    </default>
    <default class="extend">
      <general ctrlrange="-0.8 0.8"/>
    </default>
  </default>

  <worldbody>
    <light name="light" pos="0 0 6" dir="0 0 -1" directional="true" diffuse="0.8 0.8 0.8"/>
    <!-- Camera 0 "global" (METRA's order: global = 0, x = 1, y = 2, egocentric = 3). -->
    <camera name="global" pos="-10 10 10" xyaxes="-1 -1 0 1 -1 1.4" mode="trackcom"/>
    <!-- Floor: default friction (1 .005 .0001), condim 3. It collides as an infinite plane; the
         size (METRA's 15 x 15 half-size) only sets the rendered extent, grid spacing 1 m. -->
    <geom name="floor" type="plane" size="15 15 1" material="grid" condim="3"/>

    <!-- Torso on a free joint at (0, 0, .57): ellipsoid radii (.3 .27 .2), density 1000,
         67.858 kg. The eyes are massless and do not collide (visual heading cue only). -->
    <body name="torso" pos="0 0 0.57">
      <freejoint name="root"/>
      <camera name="x" mode="trackcom" pos="5 0 2" xyaxes="0 1 0 -0.37 0 0.93"/>
      <!-- METRA's quadruped camera 2 "y": (0, 4, 2) relative to the torso, tracking the COM. -->
      <camera name="y" mode="trackcom" pos="0 4 2" xyaxes="-1 0 0 0 -0.447 0.894"/>
      <camera name="egocentric" pos="0.3 0 0.11" xyaxes="0 -1 0 0 0 1" fovy="60"/>
      <geom name="torso" type="ellipsoid" size="0.3 0.27 0.2" density="1000" material="self"/>
      <geom name="eye_right" type="cylinder" size="0.05 0.01" pos="0.29 -0.1 0.08"
            euler="0 90 0" density="0" contype="0" conaffinity="0" material="eye"/>
      <geom name="eye_left" type="cylinder" size="0.05 0.01" pos="0.29 0.1 0.08"
            euler="0 90 0" density="0" contype="0" conaffinity="0" material="eye"/>
      <site name="imu" pos="0 0 0" size="0.02"/>
      <site name="velocimeter" pos="0 0 0" size="0.02"/>
      <!-- Legs: hips at (+-.2, +-.2, 0) yawed 45 (FL), -45 (FR), -135 (BR), 135 (BL) degrees.
           Per leg: hip yaw (z, -50..50) and pitch (y, -20..60), knee (y, -60..50), ankle
           (y, -45..55); thigh capsule r .08 to (.3 0 .11), shin r .065 to (.25 0 -.25), foot
           r .055 to (0 0 -.25), toe sphere at (0 0 -.3). qpos order: FL, FR, BR, BL. -->
      <body name="hip_front_left" pos=".2 .2 0" euler="0 0 45" childclass="body">
        <joint name="yaw_front_left" axis="0 0 1" range="-50 50"/>
        <joint name="pitch_front_left" axis="0 1 0" range="-20 60"/>
        <geom name="thigh_front_left" fromto="0 0 0 .3 0 .11" size=".08"/>
        <body name="knee_front_left" pos=".3 0 .11">
          <joint name="knee_front_left" axis="0 1 0" range="-60 50"/>
          <geom name="shin_front_left" fromto="0 0 0 .25 0 -.25" size=".065"/>
          <body name="ankle_front_left" pos=".25 0 -.25">
            <joint name="ankle_front_left" axis="0 1 0" range="-45 55"/>
            <geom name="foot_front_left" fromto="0 0 0 0 0 -.25" size=".055"/>
            <body name="toe_front_left" pos="0 0 -.3">
              <geom name="toe_front_left" class="toe"/>
              <site name="toe_front_left" class="toe"/>
            </body>
          </body>
        </body>
      </body>
      <body name="hip_front_right" pos=".2 -.2 0" euler="0 0 -45" childclass="body">
        <joint name="yaw_front_right" axis="0 0 1" range="-50 50"/>
        <joint name="pitch_front_right" axis="0 1 0" range="-20 60"/>
        <geom name="thigh_front_right" fromto="0 0 0 .3 0 .11" size=".08"/>
        <body name="knee_front_right" pos=".3 0 .11">
          <joint name="knee_front_right" axis="0 1 0" range="-60 50"/>
          <geom name="shin_front_right" fromto="0 0 0 .25 0 -.25" size=".065"/>
          <body name="ankle_front_right" pos=".25 0 -.25">
            <joint name="ankle_front_right" axis="0 1 0" range="-45 55"/>
            <geom name="foot_front_right" fromto="0 0 0 0 0 -.25" size=".055"/>
            <body name="toe_front_right" pos="0 0 -.3">
              <geom name="toe_front_right" class="toe"/>
              <site name="toe_front_right" class="toe"/>
            </body>
          </body>
        </body>
      </body>
      <body name="hip_back_right" pos="-.2 -.2 0" euler="0 0 -135" childclass="body">
        <joint name="yaw_back_right" axis="0 0 1" range="-50 50"/>
        <joint name="pitch_back_right" axis="0 1 0" range="-20 60"/>
        <geom name="thigh_back_right" fromto="0 0 0 .3 0 .11" size=".08"/>
        <body name="knee_back_right" pos=".3 0 .11">
          <joint name="knee_back_right" axis="0 1 0" range="-60 50"/>
          <geom name="shin_back_right" fromto="0 0 0 .25 0 -.25" size=".065"/>
          <body name="ankle_back_right" pos=".25 0 -.25">
            <joint name="ankle_back_right" axis="0 1 0" range="-45 55"/>
            <geom name="foot_back_right" fromto="0 0 0 0 0 -.25" size=".055"/>
            <body name="toe_back_right" pos="0 0 -.3">
              <geom name="toe_back_right" class="toe"/>
              <site name="toe_back_right" class="toe"/>
            </body>
          </body>
        </body>
      </body>
      <body name="hip_back_left" pos="-.2 .2 0" euler="0 0 135" childclass="body">
        <joint name="yaw_back_left" axis="0 0 1" range="-50 50"/>
        <joint name="pitch_back_left" axis="0 1 0" range="-20 60"/>
        <geom name="thigh_back_left" fromto="0 0 0 .3 0 .11" size=".08"/>
        <body name="knee_back_left" pos=".3 0 .11">
          <joint name="knee_back_left" axis="0 1 0" range="-60 50"/>
          <geom name="shin_back_left" fromto="0 0 0 .25 0 -.25" size=".065"/>
          <body name="ankle_back_left" pos=".25 0 -.25">
            <joint name="ankle_back_left" axis="0 1 0" range="-45 55"/>
            <geom name="foot_back_left" fromto="0 0 0 0 0 -.25" size=".055"/>
            <body name="toe_back_left" pos="0 0 -.3">
              <geom name="toe_back_left" class="toe"/>
              <site name="toe_back_left" class="toe"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Per leg (DMC): coupling = .333 (pitch + knee + ankle), held at 0 by an equality;
       extend = .25 pitch - .5 knee + .25 ankle; lift = .5 pitch - .5 ankle. -->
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
    <tendon name="coupling_front_left" tendon1="coupling_front_left" solref=".005 .5" solimp=".95 .99 .01"/>
    <tendon name="coupling_front_right" tendon1="coupling_front_right" solref=".005 .5" solimp=".95 .99 .01"/>
    <tendon name="coupling_back_right" tendon1="coupling_back_right" solref=".005 .5" solimp=".95 .99 .01"/>
    <tendon name="coupling_back_left" tendon1="coupling_back_left" solref=".005 .5" solimp=".95 .99 .01"/>
  </equality>

  <!-- 12 servos, per leg [yaw (joint), lift (tendon), extend (tendon)], legs FL, FR, BR, BL. -->
  <actuator>
    <general name="yaw_front_left" class="yaw" joint="yaw_front_left"/>
    <general name="lift_front_left" class="lift" tendon="lift_front_left"/>
    <general name="extend_front_left" class="extend" tendon="extend_front_left"/>
    <general name="yaw_front_right" class="yaw" joint="yaw_front_right"/>
    <general name="lift_front_right" class="lift" tendon="lift_front_right"/>
    <general name="extend_front_right" class="extend" tendon="extend_front_right"/>
    <general name="yaw_back_right" class="yaw" joint="yaw_back_right"/>
    <general name="lift_back_right" class="lift" tendon="lift_back_right"/>
    <general name="extend_back_right" class="extend" tendon="extend_back_right"/>
    <general name="yaw_back_left" class="yaw" joint="yaw_back_left"/>
    <general name="lift_back_left" class="lift" tendon="lift_back_left"/>
    <general name="extend_back_left" class="extend" tendon="extend_back_left"/>
  </actuator>

  <!-- DMC sensor order: imu accel, imu gyro, velocimeter, 4 toe forces, 4 toe torques, COM. -->
  <sensor>
    <accelerometer name="imu_accel" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <velocimeter name="velocimeter" site="velocimeter"/>
    <force name="force_toe_front_left" site="toe_front_left"/>
    <force name="force_toe_front_right" site="toe_front_right"/>
    <force name="force_toe_back_right" site="toe_back_right"/>
    <force name="force_toe_back_left" site="toe_back_left"/>
    <torque name="torque_toe_front_left" site="toe_front_left"/>
    <torque name="torque_toe_front_right" site="toe_front_right"/>
    <torque name="torque_toe_back_right" site="toe_back_right"/>
    <torque name="torque_toe_back_left" site="toe_back_left"/>
    <subtreecom name="center_of_mass" body="torso"/>
  </sensor>
</mujoco>
