<!--
  UFACTORY xArm6 with a simple two-finger gripper, written from UFACTORY's published data
  (no meshes copied): the body frames follow the xarm_description URDF frame chain, which is
  equivalent to the standard DH table (d1 = 0.267, a2 = 0.28948866, a3 = 0.0775, d4 = 0.3425,
  a5 = 0.076, d6 = 0.097 m; the a2/a3 offsets of +-1.3849179 rad are folded into the
  (0.0535, -0.2845) elbow vector). Masses and inertias are UFACTORY's link values; centres of
  mass other than link1's are placed at the middle of the link's geometry.

  The `tcp` site is the flange (where the DH table ends); `tool_tip` is the gripper's tool
  centre point, 0.172 m beyond the flange along the tool axis (xArm Gripper TCP offset).
  Included by scene.xml; opens alone too.
-->
<mujoco model="xarm6">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <default>
    <default class="xarm6">
      <joint axis="0 0 1" damping="1.0" armature="0.05"/>
      <geom contype="2" conaffinity="1" group="2" rgba="0.92 0.92 0.93 1" friction="0.8 0.02 0.001"/>
      <default class="accent">
        <geom rgba="0.18 0.19 0.21 1"/>
      </default>
      <default class="decor">
        <geom contype="0" conaffinity="0" rgba="0.18 0.19 0.21 1" mass="0"/>
      </default>
    </default>
  </default>

  <actuator>
    <!-- Torque motors; the environment switches them to position servos for joint-target control. -->
    <motor name="act1" joint="joint1" gear="50" ctrlrange="-1 1"/>
    <motor name="act2" joint="joint2" gear="50" ctrlrange="-1 1"/>
    <motor name="act3" joint="joint3" gear="32" ctrlrange="-1 1"/>
    <motor name="act4" joint="joint4" gear="32" ctrlrange="-1 1"/>
    <motor name="act5" joint="joint5" gear="32" ctrlrange="-1 1"/>
    <motor name="act6" joint="joint6" gear="20" ctrlrange="-1 1"/>
  </actuator>

  <worldbody>
    <body name="link_base" childclass="xarm6">
      <inertial pos="0 0 0.09103" mass="2.7" fullinertia="0.00494875 0.00494174 0.002219 -3.5e-06 1.25e-05 1.67e-06"/>
      <geom name="base_foot" type="cylinder" size="0.075 0.01" pos="0 0 0.01" class="accent" contype="0" conaffinity="0"/>
      <geom name="base_column" type="cylinder" size="0.06 0.085" pos="0 0 0.105" contype="0" conaffinity="0"/>

      <body name="link1" pos="0 0 0.267" gravcomp="1">
        <inertial pos="-0.002 0.02692 -0.01332" mass="2.16" fullinertia="0.00539427 0.0048979 0.00311573 1.095e-05 1.635e-06 0.000793"/>
        <joint name="joint1" range="-6.283185 6.283185"/>
        <geom name="link1_column" type="cylinder" size="0.058 0.045" pos="0 0 -0.05"/>
        <geom name="link1_shoulder" type="cylinder" size="0.06 0.065" pos="0 0.01 0" euler="1.5708 0 0"/>
        <geom name="link1_cap" type="cylinder" size="0.045 0.004" pos="0 0.078 0" euler="1.5708 0 0" class="decor"/>

        <body name="link2" quat="0.70710678 -0.70710678 0 0" gravcomp="1">
          <inertial pos="0.027 -0.142 0" mass="1.71" fullinertia="0.0248674 0.00485548 0.02387827 0 0 0"/>
          <joint name="joint2" range="-2.059 2.0944"/>
          <geom name="link2_arm" type="capsule" size="0.048" fromto="0 0 0 0.0535 -0.2845 0"/>
          <geom name="link2_band" type="cylinder" size="0.05 0.012" pos="0.0268 -0.142 0" zaxis="0.185 -0.983 0" class="decor"/>

          <body name="link3" pos="0.0535 -0.2845 0" gravcomp="1">
            <inertial pos="0.04 0.03 0" mass="1.384" fullinertia="0.0053694 0.0032423 0.00501731 0 0 0"/>
            <joint name="joint3" range="-3.927 0.19198"/>
            <geom name="link3_elbow" type="cylinder" size="0.055 0.06" pos="0 0 0"/>
            <geom name="link3_offset" type="capsule" size="0.045" fromto="0 0 0 0.0775 0.04 0"/>
            <geom name="link3_cap" type="cylinder" size="0.04 0.004" pos="0 0 0.062" class="decor"/>

            <body name="link4" pos="0.0775 0.3425 0" quat="0.70710678 -0.70710678 0 0" gravcomp="1">
              <inertial pos="0 0 -0.16" mass="1.115" fullinertia="0.00439263 0.0040077 0.00110321 5.028e-05 1.374e-05 0.00045338"/>
              <joint name="joint4" range="-6.283185 6.283185"/>
              <geom name="link4_forearm" type="capsule" size="0.042" fromto="0 0 -0.29 0 0 -0.06"/>
              <geom name="link4_band" type="cylinder" size="0.044 0.01" pos="0 0 -0.27" class="decor"/>

              <body name="link5" quat="0.70710678 0.70710678 0 0" gravcomp="1">
                <inertial pos="0.04 0.03 0" mass="1.275" fullinertia="0.001202758 0.0022876 0.0026866 0.000492428 -0.00039147 -0.0001235"/>
                <joint name="joint5" range="-1.69297 3.14159265"/>
                <geom name="link5_wrist" type="cylinder" size="0.045 0.05" pos="0 0 0"/>
                <geom name="link5_offset" type="capsule" size="0.038" fromto="0 0 0 0.076 0 0"/>
                <geom name="link5_hub" type="cylinder" size="0.038 0.035" pos="0.076 0.05 0" euler="1.5708 0 0"/>

                <body name="link6" pos="0.076 0.097 0" quat="0.70710678 -0.70710678 0 0" gravcomp="1">
                  <inertial pos="0 0 -0.01" mass="0.1096" fullinertia="4.5293e-05 4.8111e-05 7.9715e-05 0 0 0"/>
                  <joint name="joint6" range="-6.283185 6.283185"/>
                  <geom name="link6_flange" type="cylinder" size="0.033 0.008" pos="0 0 -0.008" class="accent"/>
                  <site name="tcp" pos="0 0 0" size="0.006" rgba="0.1 0.4 0.9 1" group="4"/>

                  <body name="gripper" gravcomp="1">
                    <inertial pos="0 0 0.048" mass="0.54156" diaginertia="0.00047106 0.00033072 0.00025642"/>
                    <geom name="gripper_body" type="box" size="0.03 0.045 0.04" pos="0 0 0.04" class="accent"/>
                    <geom name="gripper_finger_left" type="box" size="0.008 0.01 0.045" pos="0 0.03 0.125"/>
                    <geom name="gripper_finger_right" type="box" size="0.008 0.01 0.045" pos="0 -0.03 0.125"/>
                    <site name="tool_tip" pos="0 0 0.172" size="0.008" rgba="0.1 0.45 0.95 1" group="4"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
