<?xml version="1.0"?>
<!--
  A five-joint arm with a two-finger gripper, dimensioned after the Neuronics Katana 6M180:
  base to shoulder axis 0.2015 m, upper arm 0.190 m, forearm 0.139 m, wrist pitch axis to fingertips 0.185 m.
  Joints: base yaw (z), shoulder, elbow and wrist pitch (y), wrist roll (z), two prismatic fingers.
  At zero the arm stands straight up; "ee_link" is the fingertip centre, its z axis along the fingers.
  Primitive geometry only, so SAPIEN and pinocchio load it without meshes.
-->
<robot name="katana6m">
  <material name="aluminium"><color rgba="0.72 0.74 0.76 1"/></material>
  <material name="anthracite"><color rgba="0.16 0.17 0.19 1"/></material>
  <material name="rubber"><color rgba="0.08 0.08 0.08 1"/></material>

  <link name="arm_base">
    <inertial>
      <origin xyz="0 0 0.072"/>
      <mass value="1.2"/>
      <inertia ixx="0.00365" ixy="0" ixz="0" iyy="0.00365" iyz="0" izz="0.00338"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.072"/>
      <geometry><cylinder radius="0.075" length="0.14"/></geometry>
      <material name="anthracite"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.072"/>
      <geometry><cylinder radius="0.075" length="0.14"/></geometry>
    </collision>
  </link>

  <joint name="joint_base_yaw" type="revolute">
    <parent link="arm_base"/>
    <child link="link_column"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.95" upper="2.95" effort="40" velocity="2.0"/>
  </joint>
  <link name="link_column">
    <inertial>
      <origin xyz="0 0 0.18"/>
      <mass value="0.9"/>
      <inertia ixx="0.00095" ixy="0" ixz="0" iyy="0.00095" iyz="0" izz="0.00136"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.166"/>
      <geometry><cylinder radius="0.055" length="0.044"/></geometry>
      <material name="aluminium"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.2015"/>
      <geometry><box size="0.08 0.11 0.07"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.166"/>
      <geometry><cylinder radius="0.055" length="0.044"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.2015"/>
      <geometry><box size="0.08 0.11 0.07"/></geometry>
    </collision>
  </link>

  <joint name="joint_shoulder" type="revolute">
    <parent link="link_column"/>
    <child link="link_upper_arm"/>
    <origin xyz="0 0 0.2015"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.2" upper="2.2" effort="40" velocity="2.0"/>
  </joint>
  <link name="link_upper_arm">
    <inertial>
      <origin xyz="0 0 0.095"/>
      <mass value="0.7"/>
      <inertia ixx="0.00232" ixy="0" ixz="0" iyy="0.00225" iyz="0" izz="0.00036"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.095"/>
      <geometry><box size="0.05 0.06 0.15"/></geometry>
      <material name="aluminium"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.19" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.03" length="0.07"/></geometry>
      <material name="anthracite"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.095"/>
      <geometry><box size="0.05 0.06 0.15"/></geometry>
    </collision>
  </link>

  <joint name="joint_elbow" type="revolute">
    <parent link="link_upper_arm"/>
    <child link="link_forearm"/>
    <origin xyz="0 0 0.190"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="30" velocity="2.0"/>
  </joint>
  <link name="link_forearm">
    <inertial>
      <origin xyz="0 0 0.0695"/>
      <mass value="0.5"/>
      <inertia ixx="0.00091" ixy="0" ixz="0" iyy="0.00089" iyz="0" izz="0.00019"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0695"/>
      <geometry><box size="0.045 0.05 0.10"/></geometry>
      <material name="aluminium"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.139" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.026" length="0.06"/></geometry>
      <material name="anthracite"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0695"/>
      <geometry><box size="0.045 0.05 0.10"/></geometry>
    </collision>
  </link>

  <joint name="joint_wrist_pitch" type="revolute">
    <parent link="link_forearm"/>
    <child link="link_wrist"/>
    <origin xyz="0 0 0.139"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="15" velocity="2.5"/>
  </joint>
  <link name="link_wrist">
    <inertial>
      <origin xyz="0 0 0.03"/>
      <mass value="0.25"/>
      <inertia ixx="0.000117" ixy="0" ixz="0" iyy="0.000117" iyz="0" izz="0.000084"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.035"/>
      <geometry><box size="0.045 0.045 0.05"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.035"/>
      <geometry><box size="0.045 0.045 0.05"/></geometry>
    </collision>
  </link>

  <joint name="joint_wrist_roll" type="revolute">
    <parent link="link_wrist"/>
    <child link="link_gripper"/>
    <origin xyz="0 0 0.06"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="10" velocity="3.0"/>
  </joint>
  <link name="link_gripper">
    <inertial>
      <origin xyz="0 0 0.0275"/>
      <mass value="0.35"/>
      <inertia ixx="0.000231" ixy="0" ixz="0" iyy="0.000161" iyz="0" izz="0.000216"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0275"/>
      <geometry><box size="0.05 0.07 0.055"/></geometry>
      <material name="anthracite"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0275"/>
      <geometry><box size="0.05 0.07 0.055"/></geometry>
    </collision>
  </link>

  <joint name="joint_finger_left" type="prismatic">
    <parent link="link_gripper"/>
    <child link="link_finger_left"/>
    <origin xyz="0 0.0085 0.055"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.025" effort="20" velocity="0.1"/>
  </joint>
  <link name="link_finger_left">
    <inertial>
      <origin xyz="0 0 0.035"/>
      <mass value="0.04"/>
      <inertia ixx="0.0000172" ixy="0" ixz="0" iyy="0.0000177" iyz="0" izz="0.0000022"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.035"/>
      <geometry><box size="0.02 0.016 0.07"/></geometry>
      <material name="rubber"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.035"/>
      <geometry><box size="0.02 0.016 0.07"/></geometry>
    </collision>
  </link>

  <joint name="joint_finger_right" type="prismatic">
    <parent link="link_gripper"/>
    <child link="link_finger_right"/>
    <origin xyz="0 -0.0085 0.055"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.025" effort="20" velocity="0.1"/>
  </joint>
  <link name="link_finger_right">
    <inertial>
      <origin xyz="0 0 0.035"/>
      <mass value="0.04"/>
      <inertia ixx="0.0000172" ixy="0" ixz="0" iyy="0.0000177" iyz="0" izz="0.0000022"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.035"/>
      <geometry><box size="0.02 0.016 0.07"/></geometry>
      <material name="rubber"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.035"/>
      <geometry><box size="0.02 0.016 0.07"/></geometry>
    </collision>
  </link>

  <joint name="joint_ee" type="fixed">
    <parent link="link_gripper"/>
    <child link="ee_link"/>
    <origin xyz="0 0 0.125"/>
  </joint>
  <link name="ee_link">
    <inertial>
      <mass value="0.001"/>
      <inertia ixx="0.00000002" ixy="0" ixz="0" iyy="0.00000002" iyz="0" izz="0.00000002"/>
    </inertial>
  </link>
</robot>
