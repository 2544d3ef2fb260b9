<?xml version="1.0"?>
<!-- A second, deliberately different robot: a box with a spinning arm and a slider (2 motors,
     3 tactile sensors). It exists to prove that nothing in TbT hard-wires the M3-Neony's 22
     motors and 90 sensors: every process runs on it unchanged, given this directory as its robot. -->
<robot name="turntable">
  <link name="base">
    <inertial><origin xyz="0 0 0.05"/><mass value="1"/>
      <inertia ixx="0.00167" ixy="0" ixz="0" iyy="0.00167" iyz="0" izz="0.00167"/></inertial>
    <visual><origin xyz="0 0 0.05"/><geometry><box size="0.1 0.1 0.1"/></geometry></visual>
    <collision><origin xyz="0 0 0.05"/><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
  </link>
  <link name="arm">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.2"/>
      <inertia ixx="0.00002" ixy="0" ixz="0" iyy="0.00067" iyz="0" izz="0.00067"/></inertial>
    <visual><origin xyz="0.1 0 0"/><geometry><box size="0.2 0.02 0.02"/></geometry></visual>
    <collision><origin xyz="0.1 0 0"/><geometry><box size="0.2 0.02 0.02"/></geometry></collision>
  </link>
  <link name="slider">
    <inertial><mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/></inertial>
  </link>
  <link name="imu_link"/>
  <joint name="spin" type="continuous">
    <parent link="base"/><child link="arm"/><origin xyz="0 0 0.11"/><axis xyz="0 0 1"/>
    <limit effort="1" velocity="3"/>
    <dynamics damping="0.01" friction="0.01"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="arm"/><child link="slider"/><origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.05" effort="10" velocity="0.1"/>
  </joint>
  <joint name="imu_joint" type="fixed">
    <parent link="base"/><child link="imu_link"/><origin xyz="0 0 0.02"/>
  </joint>
</robot>
