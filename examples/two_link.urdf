<?xml version="1.0"?>
<robot name="seed_two_link">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="0.15 0 0"/><mass value="2.0"/><inertia ixx="1.5e-08" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.015"/></inertial>
    <visual><origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.01" length="0.3"/></geometry></visual>
  </link>
  <joint name="phi" type="revolute"><parent link="base"/><child link="link1"/><origin xyz="0.0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/></joint>
  <link name="link2">
    <inertial><origin xyz="0.15 0 0"/><mass value="1.0"/><inertia ixx="7.5e-09" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0075"/></inertial>
    <visual><origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.01" length="0.3"/></geometry></visual>
  </link>
  <joint name="psi" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/></joint>
  <link name="tool"/>
  <joint name="tool_joint" type="fixed"><parent link="link2"/><child link="tool"/><origin xyz="0.3 0 0"/></joint>
</robot>
