<?xml version="1.0"?>
<robot name="underactuated3">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="0.15 0 0"/><mass value="2.0"/><inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0152" iyz="0" izz="0.0152"/></inertial>
    <visual><origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.3"/></geometry></visual>
  </link>
  <joint name="a1" type="continuous"><parent link="base"/><child link="link1"/><origin xyz="0.0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="link2">
    <inertial><origin xyz="0.125 0 0"/><mass value="1.0"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.005308333333333334" iyz="0" izz="0.005308333333333334"/></inertial>
    <visual><origin xyz="0.125 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.25"/></geometry></visual>
  </link>
  <joint name="p2" type="continuous"><parent link="link1"/><child link="link2"/><origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="link3">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.6"/><inertia ixx="0.00012" ixy="0" ixz="0" iyy="0.00206" iyz="0" izz="0.00206"/></inertial>
    <visual><origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.2"/></geometry></visual>
  </link>
  <joint name="p3" type="continuous"><parent link="link2"/><child link="link3"/><origin xyz="0.25 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="tool"/>
  <joint name="tool_joint" type="fixed"><parent link="link3"/><child link="tool"/><origin xyz="0.2 0 0"/></joint>
</robot>
