<?xml version="1.0"?>
<robot name="features" version="1.0">
  <link name="base"><inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="2"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <link name="a"><inertial><origin xyz="0.1 0 0" rpy="0.1 0.2 0.3"/><mass value="1"/><inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <visual><geometry><box size="0.1 0.1 0.1"/></geometry><material name="red"><color rgba="1 0 0 1"/></material></visual>
    <collision><geometry><cylinder radius="0.05" length="0.2"/></geometry></collision></link>
  <link name="b"><inertial><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="c"/>
  <link name="tool"/>
  <joint name="yaw" type="revolute"><origin xyz="0 0 0.2" rpy="0 0 1.57"/><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="10" velocity="1"/></joint>
  <joint name="slide" type="prismatic"><origin xyz="0.3 0 0"/><parent link="a"/><child link="b"/><axis xyz="1 1 0"/><limit lower="0" upper="0.2" effort="10" velocity="1"/></joint>
  <joint name="spin" type="continuous"><parent link="b"/><child link="c"/><axis xyz="0 1 0"/><mimic joint="yaw" multiplier="-2" offset="0.1"/></joint>
  <joint name="weld" type="fixed"><origin xyz="0 0 0.05" rpy="3.14 0 0"/><parent link="c"/><child link="tool"/></joint>
  <gazebo reference="a"><material>Gazebo/Red</material></gazebo>
</robot>
