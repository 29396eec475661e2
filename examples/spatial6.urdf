<?xml version="1.0"?>
<robot name="spatial6">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="0.05 0 0"/><mass value="3.0"/><inertia ixx="0.0006000000000000001" ixy="0" ixz="0" iyy="0.0028000000000000004" iyz="0" izz="0.0028000000000000004"/></inertial>
    <visual><origin xyz="0.05 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.1"/></geometry></visual>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/><origin xyz="0.0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/></joint>
  <link name="link2">
    <inertial><origin xyz="0.2 0 0"/><mass value="2.5"/><inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.03358333333333334" iyz="0" izz="0.03358333333333334"/></inertial>
    <visual><origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.4"/></geometry></visual>
  </link>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0.1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/></joint>
  <link name="link3">
    <inertial><origin xyz="0.175 0 0"/><mass value="2.0"/><inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.020616666666666665" iyz="0" izz="0.020616666666666665"/></inertial>
    <visual><origin xyz="0.175 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.35"/></geometry></visual>
  </link>
  <joint name="j3" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0.4 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/></joint>
  <link name="link4">
    <inertial><origin xyz="0.125 0 0"/><mass value="1.0"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.005308333333333334" iyz="0" izz="0.005308333333333334"/></inertial>
    <visual><origin xyz="0.125 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.25"/></geometry></visual>
  </link>
  <joint name="j4" type="revolute"><parent link="link3"/><child link="link4"/><origin xyz="0.35 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/></joint>
  <link name="link5">
    <inertial><origin xyz="0.075 0 0"/><mass value="0.8"/><inertia ixx="0.00016" ixy="0" ixz="0" iyy="0.00158" iyz="0" izz="0.00158"/></inertial>
    <visual><origin xyz="0.075 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.15"/></geometry></visual>
  </link>
  <joint name="j5" type="revolute"><parent link="link4"/><child link="link5"/><origin xyz="0.25 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/></joint>
  <link name="link6">
    <inertial><origin xyz="0.05 0 0"/><mass value="0.3"/><inertia ixx="6e-05" ixy="0" ixz="0" iyy="0.00028000000000000003" iyz="0" izz="0.00028000000000000003"/></inertial>
    <visual><origin xyz="0.05 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.1"/></geometry></visual>
  </link>
  <joint name="j6" type="revolute"><parent link="link5"/><child link="link6"/><origin xyz="0.15 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/></joint>
  <link name="tool"/>
  <joint name="tool_joint" type="fixed"><parent link="link6"/><child link="tool"/><origin xyz="0.1 0 0"/></joint>
</robot>
