<mujoco model="flipbot_stack">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" iterations="16" ls_iterations="10" solver="Newton" cone="pyramidal" integrator="implicitfast" gravity="0 0 -9.81">
    <flag warmstart="enable"/>
  </option>
  <asset>
    <material name="paper" rgba=".95 .95 .9 1"/>
  </asset>
  <default>
    <geom contype="0" conaffinity="0" condim="3"/>
    <joint damping="2e-5" armature="2e-06"/>
  </default>
  <worldbody>
    <geom name="table" type="plane" size="1 1 0.01" group="2"/>
    <body name="stack" gravcomp="1">
      <joint name="stack_z" type="slide" axis="0 0 1" armature="0.02" damping="2"/>
      <inertial pos="0 0 0" mass="0.02" diaginertia="1e-5 1e-5 1e-5"/>
      <geom name="block" type="box" size="0.08 0.5 0.01" pos="0.08 0 -0.01" group="2" rgba=".8 .8 .75 1"/>
    </body>
    <geom name="wall" type="box" size="0.005 0.5 0.05" pos="-1 0 0.05" group="2" rgba=".5 .4 .3 1"/>
    <body name="sheet0_link0" pos="0 0 0">
      <joint name="sheet0_x" type="slide" axis="1 0 0" range="-1 1" armature="0.01"/>
      <joint name="sheet0_z" type="slide" axis="0 0 1" range="-1 1" armature="0.01"/>
      <joint name="sheet0_hinge0" type="hinge" axis="0 1 0"/>
      <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
      <geom name="sheet0_geom0" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.95 .95 .9 1"/>
      <geom name="sheet0_point0" type="sphere" pos="0.0 0 0" size="0.005" group="4" mass="0"/>
      <geom name="sheet0_geom0_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
      <body name="sheet0_link1" pos="0.022857142857142857 0 0">
        <joint name="sheet0_hinge1" type="hinge" axis="0 1 0"/>
        <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="sheet0_geom1" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.95 .95 .9 1"/>
        <geom name="sheet0_point1" type="sphere" pos="0.0 0 0" size="0.005" group="4" mass="0"/>
        <geom name="sheet0_geom1_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
        <body name="sheet0_link2" pos="0.022857142857142857 0 0">
          <joint name="sheet0_hinge2" type="hinge" axis="0 1 0"/>
          <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
          <geom name="sheet0_geom2" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.95 .95 .9 1"/>
          <geom name="sheet0_point2" type="sphere" pos="0.0 0 0" size="0.005" group="4" mass="0"/>
          <geom name="sheet0_geom2_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
          <body name="sheet0_link3" pos="0.022857142857142857 0 0">
            <joint name="sheet0_hinge3" type="hinge" axis="0 1 0"/>
            <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
            <geom name="sheet0_geom3" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.95 .95 .9 1"/>
            <geom name="sheet0_point3" type="sphere" pos="0.0 0 0" size="0.005" group="4" mass="0"/>
            <geom name="sheet0_geom3_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
            <body name="sheet0_link4" pos="0.022857142857142857 0 0">
              <joint name="sheet0_hinge4" type="hinge" axis="0 1 0"/>
              <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
              <geom name="sheet0_geom4" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.95 .95 .9 1"/>
              <geom name="sheet0_point4" type="sphere" pos="0.0 0 0" size="0.005" group="4" mass="0"/>
              <geom name="sheet0_geom4_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
              <body name="sheet0_link5" pos="0.022857142857142857 0 0">
                <joint name="sheet0_hinge5" type="hinge" axis="0 1 0"/>
                <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
                <geom name="sheet0_geom5" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.95 .95 .9 1"/>
                <geom name="sheet0_point5" type="sphere" pos="0.0 0 0" size="0.005" group="4" mass="0"/>
                <geom name="sheet0_geom5_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
                <body name="sheet0_link6" pos="0.022857142857142857 0 0">
                  <joint name="sheet0_hinge6" type="hinge" axis="0 1 0"/>
                  <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
                  <geom name="sheet0_geom6" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.95 .95 .9 1"/>
                  <geom name="sheet0_point6" type="sphere" pos="0.0 0 0" size="0.005" group="4" mass="0"/>
                  <geom name="sheet0_point7" type="sphere" pos="0.022857142857142857 0 0" size="0.005" group="4" mass="0"/>
                  <geom name="sheet0_geom6_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="sheet1_link0" pos="0 0 0">
      <joint name="sheet1_x" type="slide" axis="1 0 0" range="-1 1" armature="0.01"/>
      <joint name="sheet1_z" type="slide" axis="0 0 1" range="-1 1" armature="0.01"/>
      <joint name="sheet1_hinge0" type="hinge" axis="0 1 0"/>
      <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
      <geom name="sheet1_geom0" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.85 .95 .9 1"/>
      <geom name="sheet1_point0" type="sphere" pos="0.0 0 0" size="0.005" group="4" mass="0"/>
      <geom name="sheet1_bed0" type="capsule" fromto="0 0 -0.0016 0.022857142857142857 0 -0.0016" size="0.002" group="4" mass="0"/>
      <geom name="sheet1_geom0_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
      <body name="sheet1_link1" pos="0.022857142857142857 0 0">
        <joint name="sheet1_hinge1" type="hinge" axis="0 1 0"/>
        <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="sheet1_geom1" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.85 .95 .9 1"/>
        <geom name="sheet1_point1" type="sphere" pos="0.0 0 0" size="0.005" group="4" mass="0"/>
        <geom name="sheet1_bed1" type="capsule" fromto="0 0 -0.0016 0.022857142857142857 0 -0.0016" size="0.002" group="4" mass="0"/>
        <geom name="sheet1_geom1_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
        <body name="sheet1_link2" pos="0.022857142857142857 0 0">
          <joint name="sheet1_hinge2" type="hinge" axis="0 1 0"/>
          <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
          <geom name="sheet1_geom2" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.85 .95 .9 1"/>
          <geom name="sheet1_point2" type="sphere" pos="0.0 0 0" size="0.005" group="4" mass="0"/>
          <geom name="sheet1_bed2" type="capsule" fromto="0 0 -0.0016 0.022857142857142857 0 -0.0016" size="0.002" group="4" mass="0"/>
          <geom name="sheet1_geom2_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
          <body name="sheet1_link3" pos="0.022857142857142857 0 0">
            <joint name="sheet1_hinge3" type="hinge" axis="0 1 0"/>
            <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
            <geom name="sheet1_geom3" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.85 .95 .9 1"/>
            <geom name="sheet1_point3" type="sphere" pos="0.0 0 0" size="0.005" group="4" mass="0"/>
            <geom name="sheet1_bed3" type="capsule" fromto="0 0 -0.0016 0.022857142857142857 0 -0.0016" size="0.002" group="4" mass="0"/>
            <geom name="sheet1_geom3_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
            <body name="sheet1_link4" pos="0.022857142857142857 0 0">
              <joint name="sheet1_hinge4" type="hinge" axis="0 1 0"/>
              <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
              <geom name="sheet1_geom4" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.85 .95 .9 1"/>
              <geom name="sheet1_point4" type="sphere" pos="0.0 0 0" size="0.005" group="4" mass="0"/>
              <geom name="sheet1_bed4" type="capsule" fromto="0 0 -0.0016 0.022857142857142857 0 -0.0016" size="0.002" group="4" mass="0"/>
              <geom name="sheet1_geom4_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
              <body name="sheet1_link5" pos="0.022857142857142857 0 0">
                <joint name="sheet1_hinge5" type="hinge" axis="0 1 0"/>
                <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
                <geom name="sheet1_geom5" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.85 .95 .9 1"/>
                <geom name="sheet1_point5" type="sphere" pos="0.0 0 0" size="0.005" group="4" mass="0"/>
                <geom name="sheet1_bed5" type="capsule" fromto="0 0 -0.0016 0.022857142857142857 0 -0.0016" size="0.002" group="4" mass="0"/>
                <geom name="sheet1_geom5_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
                <body name="sheet1_link6" pos="0.022857142857142857 0 0">
                  <joint name="sheet1_hinge6" type="hinge" axis="0 1 0"/>
                  <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
                  <geom name="sheet1_geom6" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.85 .95 .9 1"/>
                  <geom name="sheet1_point6" type="sphere" pos="0.0 0 0" size="0.005" group="4" mass="0"/>
                  <geom name="sheet1_point7" type="sphere" pos="0.022857142857142857 0 0" size="0.005" group="4" mass="0"/>
                  <geom name="sheet1_bed6" type="capsule" fromto="0 0 -0.0016 0.022857142857142857 0 -0.0016" size="0.002" group="4" mass="0"/>
                  <geom name="sheet1_geom6_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="sheet2_link0" pos="0 0 0">
      <joint name="sheet2_x" type="slide" axis="1 0 0" range="-1 1" armature="0.01"/>
      <joint name="sheet2_z" type="slide" axis="0 0 1" range="-1 1" armature="0.01"/>
      <joint name="sheet2_hinge0" type="hinge" axis="0 1 0"/>
      <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
      <geom name="sheet2_geom0" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.75 .95 .9 1"/>
      <geom name="sheet2_bed0" type="capsule" fromto="0 0 -0.0016 0.022857142857142857 0 -0.0016" size="0.002" group="4" mass="0"/>
      <geom name="sheet2_geom0_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
      <body name="sheet2_link1" pos="0.022857142857142857 0 0">
        <joint name="sheet2_hinge1" type="hinge" axis="0 1 0"/>
        <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="sheet2_geom1" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.75 .95 .9 1"/>
        <geom name="sheet2_bed1" type="capsule" fromto="0 0 -0.0016 0.022857142857142857 0 -0.0016" size="0.002" group="4" mass="0"/>
        <geom name="sheet2_geom1_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
        <body name="sheet2_link2" pos="0.022857142857142857 0 0">
          <joint name="sheet2_hinge2" type="hinge" axis="0 1 0"/>
          <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
          <geom name="sheet2_geom2" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.75 .95 .9 1"/>
          <geom name="sheet2_bed2" type="capsule" fromto="0 0 -0.0016 0.022857142857142857 0 -0.0016" size="0.002" group="4" mass="0"/>
          <geom name="sheet2_geom2_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
          <body name="sheet2_link3" pos="0.022857142857142857 0 0">
            <joint name="sheet2_hinge3" type="hinge" axis="0 1 0"/>
            <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
            <geom name="sheet2_geom3" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.75 .95 .9 1"/>
            <geom name="sheet2_bed3" type="capsule" fromto="0 0 -0.0016 0.022857142857142857 0 -0.0016" size="0.002" group="4" mass="0"/>
            <geom name="sheet2_geom3_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
            <body name="sheet2_link4" pos="0.022857142857142857 0 0">
              <joint name="sheet2_hinge4" type="hinge" axis="0 1 0"/>
              <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
              <geom name="sheet2_geom4" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.75 .95 .9 1"/>
              <geom name="sheet2_bed4" type="capsule" fromto="0 0 -0.0016 0.022857142857142857 0 -0.0016" size="0.002" group="4" mass="0"/>
              <geom name="sheet2_geom4_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
              <body name="sheet2_link5" pos="0.022857142857142857 0 0">
                <joint name="sheet2_hinge5" type="hinge" axis="0 1 0"/>
                <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
                <geom name="sheet2_geom5" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.75 .95 .9 1"/>
                <geom name="sheet2_bed5" type="capsule" fromto="0 0 -0.0016 0.022857142857142857 0 -0.0016" size="0.002" group="4" mass="0"/>
                <geom name="sheet2_geom5_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
                <body name="sheet2_link6" pos="0.022857142857142857 0 0">
                  <joint name="sheet2_hinge6" type="hinge" axis="0 1 0"/>
                  <inertial pos="0.011428571428571429 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/>
                  <geom name="sheet2_geom6" type="capsule" fromto="0 0 0 0.022857142857142857 0 0" size="0.0004" group="4" rgba="0.75 .95 .9 1"/>
                  <geom name="sheet2_bed6" type="capsule" fromto="0 0 -0.0016 0.022857142857142857 0 -0.0016" size="0.002" group="4" mass="0"/>
                  <geom name="sheet2_geom6_surface" type="box" pos="0.011428571428571429 0 0" size="0.011428571428571429 0.075 0.0004" group="1" mass="0"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="wrist" pos="0.16 0 0">
      <joint name="wrist_x" type="slide" axis="1 0 0" damping="0" armature="0"/>
      <joint name="wrist_z" type="slide" axis="0 0 1" damping="0" armature="0"/>
      <joint name="wrist_pitch" type="hinge" axis="0 1 0" damping="0" armature="0"/>
      <inertial pos="0 0 0.02" mass="0.05" diaginertia="1e-4 1e-4 1e-4"/>
      <site name="ft" pos="0 0 0.04" size="0.004"/>
      <body name="finger">
        <joint name="finger_z" type="slide" axis="0 0 1" range="-0.01 0.01" armature="0.005" damping="1" stiffness="150"/>
        <inertial pos="0 0 0" mass="0.005" diaginertia="1e-6 1e-6 1e-6"/>
        <geom name="pad" type="capsule" fromto="0 -0.049999999999999996 0 0 0.049999999999999996 0" size="0.008" group="3" rgba=".2 .5 .9 1"/>
      </body>
    </body>
  </worldbody>
  <contact>
    <pair name="top_interface:sheet0_point0:sheet1_bed0" geom1="sheet0_point0" geom2="sheet1_bed0" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="top_interface:sheet0_point1:sheet1_bed0" geom1="sheet0_point1" geom2="sheet1_bed0" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="top_interface:sheet0_point1:sheet1_bed1" geom1="sheet0_point1" geom2="sheet1_bed1" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="top_interface:sheet0_point2:sheet1_bed1" geom1="sheet0_point2" geom2="sheet1_bed1" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="top_interface:sheet0_point2:sheet1_bed2" geom1="sheet0_point2" geom2="sheet1_bed2" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="top_interface:sheet0_point3:sheet1_bed2" geom1="sheet0_point3" geom2="sheet1_bed2" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="top_interface:sheet0_point3:sheet1_bed3" geom1="sheet0_point3" geom2="sheet1_bed3" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="top_interface:sheet0_point4:sheet1_bed3" geom1="sheet0_point4" geom2="sheet1_bed3" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="top_interface:sheet0_point4:sheet1_bed4" geom1="sheet0_point4" geom2="sheet1_bed4" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="top_interface:sheet0_point5:sheet1_bed4" geom1="sheet0_point5" geom2="sheet1_bed4" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="top_interface:sheet0_point5:sheet1_bed5" geom1="sheet0_point5" geom2="sheet1_bed5" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="top_interface:sheet0_point6:sheet1_bed5" geom1="sheet0_point6" geom2="sheet1_bed5" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="top_interface:sheet0_point6:sheet1_bed6" geom1="sheet0_point6" geom2="sheet1_bed6" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="top_interface:sheet0_point7:sheet1_bed6" geom1="sheet0_point7" geom2="sheet1_bed6" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_sheet:sheet1_point0:sheet2_bed0" geom1="sheet1_point0" geom2="sheet2_bed0" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_sheet:sheet1_point1:sheet2_bed0" geom1="sheet1_point1" geom2="sheet2_bed0" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_sheet:sheet1_point1:sheet2_bed1" geom1="sheet1_point1" geom2="sheet2_bed1" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_sheet:sheet1_point2:sheet2_bed1" geom1="sheet1_point2" geom2="sheet2_bed1" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_sheet:sheet1_point2:sheet2_bed2" geom1="sheet1_point2" geom2="sheet2_bed2" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_sheet:sheet1_point3:sheet2_bed2" geom1="sheet1_point3" geom2="sheet2_bed2" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_sheet:sheet1_point3:sheet2_bed3" geom1="sheet1_point3" geom2="sheet2_bed3" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_sheet:sheet1_point4:sheet2_bed3" geom1="sheet1_point4" geom2="sheet2_bed3" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_sheet:sheet1_point4:sheet2_bed4" geom1="sheet1_point4" geom2="sheet2_bed4" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_sheet:sheet1_point5:sheet2_bed4" geom1="sheet1_point5" geom2="sheet2_bed4" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_sheet:sheet1_point5:sheet2_bed5" geom1="sheet1_point5" geom2="sheet2_bed5" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_sheet:sheet1_point6:sheet2_bed5" geom1="sheet1_point6" geom2="sheet2_bed5" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_sheet:sheet1_point6:sheet2_bed6" geom1="sheet1_point6" geom2="sheet2_bed6" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_sheet:sheet1_point7:sheet2_bed6" geom1="sheet1_point7" geom2="sheet2_bed6" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet0_geom0:block" geom1="sheet0_geom0" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet0_geom1:block" geom1="sheet0_geom1" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet0_geom2:block" geom1="sheet0_geom2" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet0_geom3:block" geom1="sheet0_geom3" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet0_geom4:block" geom1="sheet0_geom4" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet0_geom5:block" geom1="sheet0_geom5" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet0_geom6:block" geom1="sheet0_geom6" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet0_geom0:wall" geom1="sheet0_geom0" geom2="wall" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="pad_sheet:pad:sheet0_geom4" geom1="pad" geom2="sheet0_geom4" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="pad_sheet:pad:sheet0_geom5" geom1="pad" geom2="sheet0_geom5" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="pad_sheet:pad:sheet0_geom6" geom1="pad" geom2="sheet0_geom6" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet1_geom0:block" geom1="sheet1_geom0" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet1_geom1:block" geom1="sheet1_geom1" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet1_geom2:block" geom1="sheet1_geom2" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet1_geom3:block" geom1="sheet1_geom3" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet1_geom4:block" geom1="sheet1_geom4" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet1_geom5:block" geom1="sheet1_geom5" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet1_geom6:block" geom1="sheet1_geom6" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet1_geom0:wall" geom1="sheet1_geom0" geom2="wall" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="pad_sheet:pad:sheet1_geom4" geom1="pad" geom2="sheet1_geom4" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="pad_sheet:pad:sheet1_geom5" geom1="pad" geom2="sheet1_geom5" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="pad_sheet:pad:sheet1_geom6" geom1="pad" geom2="sheet1_geom6" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet2_geom0:block" geom1="sheet2_geom0" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet2_geom1:block" geom1="sheet2_geom1" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet2_geom2:block" geom1="sheet2_geom2" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet2_geom3:block" geom1="sheet2_geom3" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet2_geom4:block" geom1="sheet2_geom4" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet2_geom5:block" geom1="sheet2_geom5" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet2_geom6:block" geom1="sheet2_geom6" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="sheet_block:sheet2_geom0:wall" geom1="sheet2_geom0" geom2="wall" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="pad_sheet:pad:sheet2_geom4" geom1="pad" geom2="sheet2_geom4" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="pad_sheet:pad:sheet2_geom5" geom1="pad" geom2="sheet2_geom5" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="pad_sheet:pad:sheet2_geom6" geom1="pad" geom2="sheet2_geom6" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
    <pair name="pad_block:pad:block" geom1="pad" geom2="block" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2"/>
  </contact>
  <actuator>
    <position name="move_x" joint="wrist_x" kp="2000" kv="100"/>
    <position name="move_z" joint="wrist_z" kp="2000" kv="100"/>
    <position name="move_pitch" joint="wrist_pitch" kp="1" kv="0.02"/>
  </actuator>
  <sensor>
    <force name="ft_force" site="ft"/>
    <torque name="ft_torque" site="ft"/>
  </sensor>
</mujoco>
