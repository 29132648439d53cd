<!-- 2-D point mass for dodont's fast tests: a 1 kg ball on two slide joints (x, y) driven by two
     motors. Not a DMC model: every constant here is ours, chosen so that one 200-step episode
     (action repeat 2, 0.01 s physics) can travel several metres but not escape to infinity. -->
<mujoco model="point_mass">
  <compiler angle="degree"/>
  <!-- No gravity: the ball only moves in the x-y plane, nothing touches the floor. -->
  <option timestep="0.01" gravity="0 0 0" integrator="Euler"/>

  <visual>
    <global offwidth="256" offheight="256"/>
    <quality shadowsize="512" offsamples="0"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.1 0.2 0.3" rgb2="0.2 0.3 0.4"
             width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="light" pos="0 0 6" dir="0 0 -1" directional="true"/>
    <camera name="top" pos="0 0 12" xyaxes="1 0 0 0 1 0"/>
    <geom name="floor" type="plane" size="10 10 1" material="grid" contype="0" conaffinity="0"/>
    <body name="torso" pos="0 0 0.1">
      <!-- Damping 1 N s/m with gear 2 N: top speed 2 m/s, reached in about 1 s (mass 1 kg). -->
      <joint name="x" type="slide" axis="1 0 0" damping="1" limited="false"/>
      <joint name="y" type="slide" axis="0 1 0" damping="1" limited="false"/>
      <geom name="torso" type="sphere" size="0.1" mass="1" contype="0" conaffinity="0"
            rgba="0.7 0.5 0.3 1"/>
    </body>
  </worldbody>

  <actuator>
    <motor name="x" joint="x" gear="2" ctrllimited="true" ctrlrange="-1 1"/>
    <motor name="y" joint="y" gear="2" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
