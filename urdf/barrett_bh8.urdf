<?xml version="1.0"?>
<!--
  Barrett BH8-series three-finger hand, written for egws from the kinematic facts in docs/hands.md.

  Frames: every link frame is the modified-DH (Craig) frame of the BH8 table.
    bh_base_link  mount face of the hand = DH base frame 0; z is the approach direction (out of the palm).
    palm          fixed frame 0.080 m above the mount face (palm surface), same orientation as bh_base_link.
    fK_knuckle    DH frame 1 of finger K: x radial toward the flexion axis, z parallel to the base z.
    fK_proximal_link  DH frame 2: x from the flexion axis to the distal axis (includes Phi2), z = flexion axis.
    fK_distal_link    DH frame 3: x along the distal link (includes Phi3 = 42 deg), y toward the finger pad.
    fK_tip        DH frame 4: fingertip, A3 = 0.050 m along the distal link and D3 = 0.0095 m toward the pad;
                  its z axis is the outward normal of the pad.
  Finger layout seen from +z: F1 spread axis at x = -0.025, F2 at x = +0.025, F3 (no spread joint) points +y;
  flexion axes 0.0754 m above the mount face.  Spread 0: F1 and F2 side by side along -y, opposing F3.

  Effort limits: 1.0 N*m on every joint, the value of the grasp-quality paper.  Barrett publishes no official
  joint torque limit for the BH8.  Velocity limits are nominal values, not specifications.
  Collision = visual: primitive boxes and cylinders.  Masses per link from public BH8 models; inertias are
  those of solid boxes/cylinders of about the link's size.
-->
<robot name="barrett_bh8">

  <link name="bh_base_link">
    <inertial>
      <origin xyz="0 0 0.040" rpy="0 0 0"/>
      <mass value="0.506"/>
      <inertia ixx="5.26e-4" ixy="0" ixz="0" iyy="5.26e-4" iyz="0" izz="5.12e-4"/>
    </inertial>
    <visual name="wrist">
      <origin xyz="0 0 0.021" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.042"/></geometry>
    </visual>
    <visual name="palm_body">
      <origin xyz="0 0 0.061" rpy="0 0 0"/>
      <geometry><box size="0.076 0.046 0.038"/></geometry>
    </visual>
    <collision name="wrist">
      <origin xyz="0 0 0.021" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.042"/></geometry>
    </collision>
    <collision name="palm_body">
      <origin xyz="0 0 0.061" rpy="0 0 0"/>
      <geometry><box size="0.076 0.046 0.038"/></geometry>
    </collision>
  </link>

  <link name="palm"/>
  <joint name="palm_joint" type="fixed">
    <parent link="bh_base_link"/>
    <child link="palm"/>
    <origin xyz="0 0 0.080" rpy="0 0 0"/>
  </joint>

  <!-- ============================== finger 1 (x = -0.025, spread turns about -z) ============================== -->
  <link name="f1_knuckle">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.141"/>
      <inertia ixx="1.96e-5" ixy="0" ixz="0" iyy="6.40e-5" iyz="0" izz="5.80e-5"/>
    </inertial>
    <visual name="knuckle_box">
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <geometry><box size="0.066 0.024 0.033"/></geometry>
    </visual>
    <visual name="knuckle_cylinder">
      <origin xyz="0.050 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.015" length="0.024"/></geometry>
    </visual>
    <collision name="knuckle_box">
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <geometry><box size="0.066 0.024 0.033"/></geometry>
    </collision>
    <collision name="knuckle_cylinder">
      <origin xyz="0.050 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.015" length="0.024"/></geometry>
    </collision>
  </link>
  <joint name="f1_spread" type="revolute">
    <parent link="bh_base_link"/>
    <child link="f1_knuckle"/>
    <origin xyz="-0.025 0 0.0754" rpy="0 0 -1.5707963267948966"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0" upper="3.141592653589793" effort="1.0" velocity="2.0"/>
  </joint>

  <link name="f1_proximal_link">
    <inertial>
      <origin xyz="0.035 0 0" rpy="0 0 0"/>
      <mass value="0.062"/>
      <inertia ixx="4.60e-6" ixy="0" ixz="0" iyy="2.80e-5" iyz="0" izz="2.72e-5"/>
    </inertial>
    <visual name="proximal_box">
      <origin xyz="0.035 0 0" rpy="0 0 0"/>
      <geometry><box size="0.070 0.019 0.023"/></geometry>
    </visual>
    <collision name="proximal_box">
      <origin xyz="0.035 0 0" rpy="0 0 0"/>
      <geometry><box size="0.070 0.019 0.023"/></geometry>
    </collision>
  </link>
  <joint name="f1_proximal" type="revolute">
    <parent link="f1_knuckle"/>
    <child link="f1_proximal_link"/>
    <origin xyz="0.050 0 0" rpy="1.5707963267948966 -0.04287008023054824 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="2.443460952792061" effort="1.0" velocity="2.0"/>
  </joint>

  <link name="f1_distal_link">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.041"/>
      <inertia ixx="3.04e-6" ixy="0" ixz="0" iyy="1.37e-5" iyz="0" izz="1.31e-5"/>
    </inertial>
    <visual name="distal_joint_cylinder">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.023"/></geometry>
    </visual>
    <visual name="distal_box">
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <geometry><box size="0.050 0.013 0.023"/></geometry>
    </visual>
    <visual name="distal_tip_cylinder">
      <origin xyz="0.050 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.023"/></geometry>
    </visual>
    <collision name="distal_joint_cylinder">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.023"/></geometry>
    </collision>
    <collision name="distal_box">
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <geometry><box size="0.050 0.013 0.023"/></geometry>
    </collision>
    <collision name="distal_tip_cylinder">
      <origin xyz="0.050 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.023"/></geometry>
    </collision>
  </link>
  <joint name="f1_distal" type="revolute">
    <parent link="f1_proximal_link"/>
    <child link="f1_distal_link"/>
    <origin xyz="0.070 0 0" rpy="0 0 0.7330382858376184"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.8377580409572782" effort="1.0" velocity="2.0"/>
  </joint>

  <link name="f1_tip"/>
  <joint name="f1_tip_joint" type="fixed">
    <parent link="f1_distal_link"/>
    <child link="f1_tip"/>
    <origin xyz="0.050 0.0095 0" rpy="-1.5707963267948966 0 0"/>
  </joint>

  <!-- ============================== finger 2 (x = +0.025, spread turns about +z) ============================== -->
  <link name="f2_knuckle">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.141"/>
      <inertia ixx="1.96e-5" ixy="0" ixz="0" iyy="6.40e-5" iyz="0" izz="5.80e-5"/>
    </inertial>
    <visual name="knuckle_box">
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <geometry><box size="0.066 0.024 0.033"/></geometry>
    </visual>
    <visual name="knuckle_cylinder">
      <origin xyz="0.050 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.015" length="0.024"/></geometry>
    </visual>
    <collision name="knuckle_box">
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <geometry><box size="0.066 0.024 0.033"/></geometry>
    </collision>
    <collision name="knuckle_cylinder">
      <origin xyz="0.050 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.015" length="0.024"/></geometry>
    </collision>
  </link>
  <joint name="f2_spread" type="revolute">
    <parent link="bh_base_link"/>
    <child link="f2_knuckle"/>
    <origin xyz="0.025 0 0.0754" rpy="0 0 -1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="3.141592653589793" effort="1.0" velocity="2.0"/>
  </joint>

  <link name="f2_proximal_link">
    <inertial>
      <origin xyz="0.035 0 0" rpy="0 0 0"/>
      <mass value="0.062"/>
      <inertia ixx="4.60e-6" ixy="0" ixz="0" iyy="2.80e-5" iyz="0" izz="2.72e-5"/>
    </inertial>
    <visual name="proximal_box">
      <origin xyz="0.035 0 0" rpy="0 0 0"/>
      <geometry><box size="0.070 0.019 0.023"/></geometry>
    </visual>
    <collision name="proximal_box">
      <origin xyz="0.035 0 0" rpy="0 0 0"/>
      <geometry><box size="0.070 0.019 0.023"/></geometry>
    </collision>
  </link>
  <joint name="f2_proximal" type="revolute">
    <parent link="f2_knuckle"/>
    <child link="f2_proximal_link"/>
    <origin xyz="0.050 0 0" rpy="1.5707963267948966 -0.04287008023054824 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="2.443460952792061" effort="1.0" velocity="2.0"/>
  </joint>

  <link name="f2_distal_link">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.041"/>
      <inertia ixx="3.04e-6" ixy="0" ixz="0" iyy="1.37e-5" iyz="0" izz="1.31e-5"/>
    </inertial>
    <visual name="distal_joint_cylinder">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.023"/></geometry>
    </visual>
    <visual name="distal_box">
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <geometry><box size="0.050 0.013 0.023"/></geometry>
    </visual>
    <visual name="distal_tip_cylinder">
      <origin xyz="0.050 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.023"/></geometry>
    </visual>
    <collision name="distal_joint_cylinder">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.023"/></geometry>
    </collision>
    <collision name="distal_box">
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <geometry><box size="0.050 0.013 0.023"/></geometry>
    </collision>
    <collision name="distal_tip_cylinder">
      <origin xyz="0.050 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.023"/></geometry>
    </collision>
  </link>
  <joint name="f2_distal" type="revolute">
    <parent link="f2_proximal_link"/>
    <child link="f2_distal_link"/>
    <origin xyz="0.070 0 0" rpy="0 0 0.7330382858376184"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.8377580409572782" effort="1.0" velocity="2.0"/>
  </joint>

  <link name="f2_tip"/>
  <joint name="f2_tip_joint" type="fixed">
    <parent link="f2_distal_link"/>
    <child link="f2_tip"/>
    <origin xyz="0.050 0.0095 0" rpy="-1.5707963267948966 0 0"/>
  </joint>

  <!-- ============================== finger 3 (no spread joint, points +y) ============================== -->
  <link name="f3_knuckle">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.141"/>
      <inertia ixx="1.96e-5" ixy="0" ixz="0" iyy="6.40e-5" iyz="0" izz="5.80e-5"/>
    </inertial>
    <visual name="knuckle_box">
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <geometry><box size="0.066 0.024 0.033"/></geometry>
    </visual>
    <visual name="knuckle_cylinder">
      <origin xyz="0.050 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.015" length="0.024"/></geometry>
    </visual>
    <collision name="knuckle_box">
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <geometry><box size="0.066 0.024 0.033"/></geometry>
    </collision>
    <collision name="knuckle_cylinder">
      <origin xyz="0.050 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.015" length="0.024"/></geometry>
    </collision>
  </link>
  <joint name="f3_knuckle_joint" type="fixed">
    <parent link="bh_base_link"/>
    <child link="f3_knuckle"/>
    <origin xyz="0 0 0.0754" rpy="0 0 1.5707963267948966"/>
  </joint>

  <link name="f3_proximal_link">
    <inertial>
      <origin xyz="0.035 0 0" rpy="0 0 0"/>
      <mass value="0.062"/>
      <inertia ixx="4.60e-6" ixy="0" ixz="0" iyy="2.80e-5" iyz="0" izz="2.72e-5"/>
    </inertial>
    <visual name="proximal_box">
      <origin xyz="0.035 0 0" rpy="0 0 0"/>
      <geometry><box size="0.070 0.019 0.023"/></geometry>
    </visual>
    <collision name="proximal_box">
      <origin xyz="0.035 0 0" rpy="0 0 0"/>
      <geometry><box size="0.070 0.019 0.023"/></geometry>
    </collision>
  </link>
  <joint name="f3_proximal" type="revolute">
    <parent link="f3_knuckle"/>
    <child link="f3_proximal_link"/>
    <origin xyz="0.050 0 0" rpy="1.5707963267948966 -0.04287008023054824 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="2.443460952792061" effort="1.0" velocity="2.0"/>
  </joint>

  <link name="f3_distal_link">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.041"/>
      <inertia ixx="3.04e-6" ixy="0" ixz="0" iyy="1.37e-5" iyz="0" izz="1.31e-5"/>
    </inertial>
    <visual name="distal_joint_cylinder">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.023"/></geometry>
    </visual>
    <visual name="distal_box">
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <geometry><box size="0.050 0.013 0.023"/></geometry>
    </visual>
    <visual name="distal_tip_cylinder">
      <origin xyz="0.050 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.023"/></geometry>
    </visual>
    <collision name="distal_joint_cylinder">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.023"/></geometry>
    </collision>
    <collision name="distal_box">
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <geometry><box size="0.050 0.013 0.023"/></geometry>
    </collision>
    <collision name="distal_tip_cylinder">
      <origin xyz="0.050 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.023"/></geometry>
    </collision>
  </link>
  <joint name="f3_distal" type="revolute">
    <parent link="f3_proximal_link"/>
    <child link="f3_distal_link"/>
    <origin xyz="0.070 0 0" rpy="0 0 0.7330382858376184"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.8377580409572782" effort="1.0" velocity="2.0"/>
  </joint>

  <link name="f3_tip"/>
  <joint name="f3_tip_joint" type="fixed">
    <parent link="f3_distal_link"/>
    <child link="f3_tip"/>
    <origin xyz="0.050 0.0095 0" rpy="-1.5707963267948966 0 0"/>
  </joint>

</robot>
