<!-- Planar cheetah for dodont: the DMC cheetah's dimensions, masses, joints and motors, written from
     the facts in docs/facts/metra-dmc.md §2.3 (DMC cheetah.xml, compiled with MuJoCo 2.2.2).
     Physics 0.01 s, control 0.01 s (DMC §2.1); the env adds action repeat 2 (METRA, §0.8). -->
<mujoco model="cheetah">
  <!-- DMC: angles in degrees (the MJCF default); density-based masses rescaled to 14 kg in total. -->
  <compiler angle="degree" settotalmass="14" inertiafromgeom="true"/>
  <!-- DMC §2.1: Euler, Newton, pyramidal cones, 100 iterations, gravity -9.81. -->
  <option timestep="0.01" gravity="0 0 -9.81" integrator="Euler" solver="Newton" cone="pyramidal"
          iterations="100"/>

  <!-- Offscreen buffer for 64x64 training renders and small videos; cheap shadows, no MSAA
       (docs/facts/mujoco-rendering.md §2.3: the shadow map and MSAA dominate render cost). -->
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
  </asset>

  <default>
    <!-- DMC class "cheetah": hinges about y, limited, damping .01, armature .1, stiffness 8;
         geoms collide (contype = conaffinity = 1), condim 3, friction (.4 .1 .1). -->
    <default class="cheetah">
      <joint type="hinge" axis="0 1 0" limited="true" damping="0.01" armature="0.1" stiffness="8"/>
      <geom type="capsule" contype="1" conaffinity="1" condim="3" friction="0.4 0.1 0.1"
            material="self"/>
      <motor ctrllimited="true" ctrlrange="-1 1"/>
      <!-- DMC class "free": the root joints are unlimited and have no damping, armature or
           stiffness. -->
      <default class="free">
        <joint limited="false" damping="0" armature="0" stiffness="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="light" pos="0 0 4" dir="0 0 -1" directional="true" diffuse="0.8 0.8 0.8"/>
    <!-- The ground keeps MuJoCo's default friction (1 .005 .0001), as DMC's does. A plane collides
         as an infinite plane; its size only sets the rendered extent and a 1 m grid spacing. -->
    <geom name="ground" type="plane" pos="0 0 0" size="100 2 1" material="grid" conaffinity="1"/>

    <!-- Torso: body at (0, 0, .7); capsule radius .046 from x = -.5 to .5 plus a head capsule. -->
    <body name="torso" pos="0 0 0.7" childclass="cheetah">
      <!-- METRA's cheetah camera 0 "side": (0, -2.5, 1), euler (60, 0, 0), tracking the COM. -->
      <camera name="side" mode="trackcom" pos="0 -2.5 1" euler="60 0 0"/>
      <!-- qpos order (DMC): rootx, rootz, rooty, then the six leg hinges. -->
      <joint name="rootx" class="free" type="slide" axis="1 0 0"/>
      <joint name="rootz" class="free" type="slide" axis="0 0 1"/>
      <joint name="rooty" class="free" type="hinge" axis="0 1 0"/>
      <geom name="torso" fromto="-0.5 0 0 0.5 0 0" size="0.046"/>
      <geom name="head" pos="0.6 0 0.1" euler="0 50 0" size="0.046 0.15"/>

      <!-- Back leg. Ranges in degrees, stiffness / damping per joint (DMC table §2.3). -->
      <body name="bthigh" pos="-0.5 0 0">
        <joint name="bthigh" range="-30 60" stiffness="240" damping="6"/>
        <geom name="bthigh" pos="0.1 0 -0.13" euler="0 -218 0" size="0.046 0.145"/>
        <body name="bshin" pos="0.16 0 -0.25">
          <joint name="bshin" range="-50 50" stiffness="180" damping="4.5"/>
          <geom name="bshin" pos="-0.14 0 -0.07" euler="0 -116 0" size="0.046 0.15"/>
          <body name="bfoot" pos="-0.28 0 -0.14">
            <joint name="bfoot" range="-230 50" stiffness="120" damping="3"/>
            <geom name="bfoot" pos="0.03 0 -0.097" euler="0 -15 0" size="0.046 0.094"/>
          </body>
        </body>
      </body>

      <!-- Front leg. The fthigh upper limit of 0.40 degrees is DMC's canonical value. -->
      <body name="fthigh" pos="0.5 0 0">
        <joint name="fthigh" range="-57 0.40" stiffness="180" damping="4.5"/>
        <geom name="fthigh" pos="-0.07 0 -0.12" euler="0 30 0" size="0.046 0.133"/>
        <body name="fshin" pos="-0.14 0 -0.24">
          <joint name="fshin" range="-70 50" stiffness="120" damping="3"/>
          <geom name="fshin" pos="0.065 0 -0.09" euler="0 -34 0" size="0.046 0.106"/>
          <body name="ffoot" pos="0.13 0 -0.18">
            <joint name="ffoot" range="-28 28" stiffness="60" damping="1.5"/>
            <geom name="ffoot" pos="0.045 0 -0.07" euler="0 -34 0" size="0.046 0.07"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Six torque motors, ctrl in [-1, 1], torque = gear * ctrl; DMC actuator order and gears. -->
  <actuator>
    <motor name="bthigh" joint="bthigh" gear="120" class="cheetah"/>
    <motor name="bshin" joint="bshin" gear="90" class="cheetah"/>
    <motor name="bfoot" joint="bfoot" gear="60" class="cheetah"/>
    <motor name="fthigh" joint="fthigh" gear="90" class="cheetah"/>
    <motor name="fshin" joint="fshin" gear="60" class="cheetah"/>
    <motor name="ffoot" joint="ffoot" gear="30" class="cheetah"/>
  </actuator>

  <!-- DMC run reward reads the torso subtree COM velocity; the flip reward (HILP's custom cheetah)
       reads the torso subtree angular momentum about y. -->
  <sensor>
    <subtreelinvel name="torso_subtreelinvel" body="torso"/>
    <subtreeangmom name="torso_subtreeangmom" body="torso"/>
  </sensor>
</mujoco>
