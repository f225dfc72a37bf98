<!--
  The legible-reach scene: the xArm6 on a table (table top at z = 0), two look-alike objects
  (goal and distraction; which is which is decided per episode, their colours per clip), lights,
  and the `viewpoint` camera whose pose and projection the Viewpoint object sets at run time.
  Open it with `python -m mujoco.viewer --mjcf robot/assets/scene.xml`.
-->
<mujoco model="legible_reach">
  <include file="xarm6.xml"/>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.35 0.35 0.35" specular="0.05 0.05 0.05"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.93 0.94 0.96" rgb2="0.72 0.76 0.82" width="256" height="256"/>
    <texture name="floor_grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.76 0.78 0.8" width="256" height="256"/>
    <material name="floor" texture="floor_grid" texrepeat="8 8"/>
    <material name="table_top" rgba="0.55 0.47 0.38 1"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.4 -0.8 1.6" dir="-0.1 0.5 -1" diffuse="0.45 0.45 0.45" castshadow="true"/>
    <light name="fill" pos="0.6 0.8 1.4" dir="0 -0.5 -1" diffuse="0.2 0.2 0.2" castshadow="false"/>
    <geom name="floor" type="plane" size="3 3 0.1" pos="0 0 -0.75" material="floor" contype="0" conaffinity="0"/>
    <!-- Table top at z = 0; it collides with the arm's links (contype 1, conaffinity 2). -->
    <geom name="table" type="box" size="0.65 0.6 0.02" pos="0.35 0 -0.02" material="table_top" contype="1" conaffinity="2"/>

    <body name="goal" mocap="true" pos="0.5 0.1 0.01">
      <geom name="goal_object" type="cylinder" size="0.025 0.01" rgba="0.2 0.6 0.9 1" contype="0" conaffinity="0"/>
    </body>
    <body name="distraction" mocap="true" pos="0.5 -0.1 0.01">
      <geom name="distraction_object" type="cylinder" size="0.025 0.01" rgba="0.95 0.6 0.1 1" contype="0" conaffinity="0"/>
    </body>

    <camera name="viewpoint" mode="fixed" pos="0.45 -1.6 0.25" xyaxes="1 0 0 0 0 1" fovy="45"/>
  </worldbody>

  <keyframe>
    <key name="start" qpos="0 -0.632 -0.833 0 1.465 0"/>
  </keyframe>
</mujoco>
