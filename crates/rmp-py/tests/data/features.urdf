<?xml version="1.0"?>
<!-- A synthetic robot exercising every URDF feature rmp supports, for the
     Pinocchio cross-checks: tilted non-unit joint axes, continuous and
     prismatic joints, rpy origins, off-diagonal and rotated inertials,
     massless links, chains of fixed joints (welded inertia and frames), a
     branching tree and a mimic joint. Masses and inertias are physical. -->
<robot name="features">
  <link name="root">
    <inertial>
      <origin xyz="0.01 -0.02 0.03" rpy="0.1 0.2 0.3"/>
      <mass value="5.0"/>
      <inertia ixx="0.05" ixy="0.004" ixz="-0.003" iyy="0.06" iyz="0.002" izz="0.07"/>
    </inertial>
  </link>
  <link name="massless_link"/>
  <link name="arm_a">
    <inertial>
      <origin xyz="0.0 0.0 0.15" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.012" ixy="0.001" ixz="0" iyy="0.011" iyz="-0.0005" izz="0.003"/>
    </inertial>
  </link>
  <link name="arm_b">
    <inertial>
      <origin xyz="0.05 0.01 0.1" rpy="0.4 -0.3 1.0"/>
      <mass value="0.8"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <link name="slider">
    <inertial>
      <origin xyz="0 0 0.02"/>
      <mass value="0.6"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0015"/>
    </inertial>
  </link>
  <link name="welded_tool">
    <inertial>
      <origin xyz="0.03 0 -0.01" rpy="0 0.5 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0008" ixy="0.0001" ixz="0" iyy="0.0006" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <link name="tool_tip"/>
  <link name="wheel">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0035"/>
    </inertial>
  </link>
  <link name="leg">
    <inertial>
      <origin xyz="0 0.02 -0.2"/>
      <mass value="2.5"/>
      <inertia ixx="0.03" ixy="0" ixz="0.001" iyy="0.03" iyz="0" izz="0.004"/>
    </inertial>
  </link>
  <link name="foot">
    <inertial>
      <origin xyz="0.04 0 -0.02"/>
      <mass value="0.7"/>
      <inertia ixx="0.0007" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0022"/>
    </inertial>
  </link>
  <link name="foot_sole"/>
  <link name="finger_leader">
    <inertial>
      <origin xyz="0 0 0.02"/>
      <mass value="0.1"/>
      <inertia ixx="0.00002" ixy="0" ixz="0" iyy="0.00002" iyz="0" izz="0.00001"/>
    </inertial>
  </link>
  <link name="finger_follower">
    <inertial>
      <origin xyz="0 0 0.02"/>
      <mass value="0.1"/>
      <inertia ixx="0.00002" ixy="0" ixz="0" iyy="0.00002" iyz="0" izz="0.00001"/>
    </inertial>
  </link>

  <joint name="root_to_massless" type="fixed">
    <parent link="root"/><child link="massless_link"/>
    <origin xyz="0 0 0.2" rpy="0.0 0.0 0.7"/>
  </joint>
  <joint name="shoulder_tilted" type="revolute">
    <parent link="massless_link"/><child link="arm_a"/>
    <origin xyz="0.1 0.05 0.0" rpy="0.3 -0.2 0.1"/>
    <axis xyz="1 2 0.5"/>
    <limit lower="-1.5" upper="1.2" effort="10" velocity="2"/>
  </joint>
  <joint name="elbow_continuous" type="continuous">
    <parent link="arm_a"/><child link="arm_b"/>
    <origin xyz="0 0 0.3" rpy="0 0.4 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="linear_slide" type="prismatic">
    <parent link="arm_b"/><child link="slider"/>
    <origin xyz="0.02 0 0.2" rpy="-0.2 0 0.5"/>
    <axis xyz="0.3 -0.4 1.2"/>
    <limit lower="-0.1" upper="0.25" effort="50" velocity="0.5"/>
  </joint>
  <joint name="tool_weld" type="fixed">
    <parent link="slider"/><child link="welded_tool"/>
    <origin xyz="0 0.05 0.05" rpy="0.9 0 -0.4"/>
  </joint>
  <joint name="tip_weld" type="fixed">
    <parent link="welded_tool"/><child link="tool_tip"/>
    <origin xyz="0.1 0 0" rpy="0 0 1.57"/>
  </joint>
  <joint name="wheel_spin" type="continuous">
    <parent link="root"/><child link="wheel"/>
    <origin xyz="-0.1 0 0.1" rpy="1.5707963 0 0"/>
    <axis xyz="0 0 -1"/>
  </joint>
  <joint name="hip" type="revolute">
    <parent link="root"/><child link="leg"/>
    <origin xyz="0 -0.1 -0.05" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.8" upper="0.9" effort="10" velocity="2"/>
  </joint>
  <joint name="ankle" type="revolute">
    <parent link="leg"/><child link="foot"/>
    <origin xyz="0 0 -0.4" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="10" velocity="2"/>
  </joint>
  <joint name="sole_weld" type="fixed">
    <parent link="foot"/><child link="foot_sole"/>
    <origin xyz="0.05 0 -0.05" rpy="0 0 0"/>
  </joint>
  <joint name="finger_joint" type="revolute">
    <parent link="welded_tool"/><child link="finger_leader"/>
    <origin xyz="0 0.02 0.03"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="1" velocity="1"/>
  </joint>
  <joint name="finger_mimic" type="revolute">
    <parent link="welded_tool"/><child link="finger_follower"/>
    <origin xyz="0 -0.02 0.03"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="1" velocity="1"/>
    <mimic joint="finger_joint" multiplier="-1.5" offset="0.1"/>
  </joint>
</robot>
