<?xml version="1.0"?>
<!-- A planar 3-link arm on a satellite body (the base_link, which has no inertial here:
     its mass and inertia come from the robot config's base_body). Every joint is
     actuated; the base is free in the plane (base: planar). Links lie along x. -->
<robot name="space_planar3">
  <material name="satellite_gold"><color rgba="0.85 0.70 0.25 1"/></material>
  <material name="link_blue"><color rgba="0.15 0.35 0.85 1"/></material>
  <link name="base_link">
    <visual><geometry><box size="0.6 0.6 0.1"/></geometry><material name="satellite_gold"/></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit effort="10.0" lower="-100" upper="100" velocity="100"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0.5 0 0"/><mass value="1.0"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.0833333" iyz="0" izz="0.0833333"/></inertial>
    <visual><origin xyz="0.5 0 0"/><geometry><box size="1.0 0.05 0.05"/></geometry><material name="link_blue"/></visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit effort="10.0" lower="-100" upper="100" velocity="100"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.4 0 0"/><mass value="0.8"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.0426667" iyz="0" izz="0.0426667"/></inertial>
    <visual><origin xyz="0.4 0 0"/><geometry><box size="0.8 0.05 0.05"/></geometry><material name="link_blue"/></visual>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit effort="5.0" lower="-100" upper="100" velocity="100"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="0.3 0 0"/><mass value="0.6"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.018" iyz="0" izz="0.018"/></inertial>
    <visual><origin xyz="0.3 0 0"/><geometry><box size="0.6 0.05 0.05"/></geometry><material name="link_blue"/></visual>
  </link>
  <joint name="ee_joint" type="fixed"><parent link="link3"/><child link="ee"/><origin xyz="0.6 0 0"/></joint>
  <link name="ee"/>
</robot>
