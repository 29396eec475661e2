<?xml version="1.0"?>
<robot name="planar4">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="0.175 0 0"/><mass value="2.0"/><inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.020616666666666665" iyz="0" izz="0.020616666666666665"/></inertial>
    <visual><origin xyz="0.175 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.35"/></geometry></visual>
  </link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="link1"/><origin xyz="0.0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/></joint>
  <link name="link2">
    <inertial><origin xyz="0.15 0 0"/><mass value="1.2"/><inertia ixx="0.00024" ixy="0" ixz="0" iyy="0.00912" iyz="0" izz="0.00912"/></inertial>
    <visual><origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.3"/></geometry></visual>
  </link>
  <joint name="elbow" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0.35 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/></joint>
  <link name="link3">
    <inertial><origin xyz="0.075 0 0"/><mass value="0.6"/><inertia ixx="0.00012" ixy="0" ixz="0" iyy="0.0011849999999999999" iyz="0" izz="0.0011849999999999999"/></inertial>
    <visual><origin xyz="0.075 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.15"/></geometry></visual>
  </link>
  <joint name="wrist" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/></joint>
  <link name="link4">
    <inertial><origin xyz="0.05 0 0"/><mass value="0.4"/><inertia ixx="8e-05" ixy="0" ixz="0" iyy="0.0003733333333333334" iyz="0" izz="0.0003733333333333334"/></inertial>
    <visual><origin xyz="0.05 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.1"/></geometry></visual>
  </link>
  <joint name="hand" type="revolute"><parent link="link3"/><child link="link4"/><origin xyz="0.15 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/></joint>
  <link name="tool"/>
  <joint name="tool_joint" type="fixed"><parent link="link4"/><child link="tool"/><origin xyz="0.1 0 0"/></joint>
</robot>
