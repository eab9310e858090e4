<?xml version="1.0"?>
<robot name="painter6_tight">
  <!-- test copy of painter6 with joint_1 limited to +-0.1 rad (5.7 deg) -->
  <link name="base_link">
    <inertial><mass value="250"/><origin xyz="0 0 0.25"/>
      <inertia ixx="20" ixy="0" ixz="0" iyy="20" iyz="0" izz="15"/></inertial>
  </link>
  <link name="link_1">
    <inertial><mass value="170"/><origin xyz="0.05 0 0.2"/>
      <inertia ixx="7.15417" ixy="0" ixz="0" iyy="7.96875" iyz="0" izz="9.38542"/></inertial>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/><child link="link_1"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.1" upper="0.1" velocity="2.268928" effort="6000"/>
  </joint>
  <link name="link_2">
    <inertial><mass value="130"/><origin xyz="0 0 0.47"/>
      <inertia ixx="14.2177" ixy="0" ixz="0" iyy="13.9577" iyz="0" izz="1.95867"/></inertial>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/><child link="link_2"/>
    <origin xyz="0.2 0 0.35" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.570796" upper="1.919862" velocity="2.094395" effort="9000"/>
  </joint>
  <link name="link_3">
    <inertial><mass value="90"/><origin xyz="0.12 0 0.1"/>
      <inertia ixx="1.59375" ixy="0" ixz="0" iyy="2.79375" iyz="0" izz="2.55"/></inertial>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/><child link="link_3"/>
    <origin xyz="0 0 0.95" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.396263" upper="2.967060" velocity="2.443461" effort="5000"/>
  </joint>
  <link name="link_4">
    <inertial><mass value="50"/><origin xyz="0.4 0 0"/>
      <inertia ixx="0.333333" ixy="0" ixz="0" iyy="3.17708" iyz="0" izz="3.17708"/></inertial>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/><child link="link_4"/>
    <origin xyz="0.3 0 0.15" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-4.712389" upper="4.712389" velocity="6.981317" effort="800"/>
  </joint>
  <link name="link_5">
    <inertial><mass value="12"/><origin xyz="0.06 0 0.06"/>
      <inertia ixx="0.045" ixy="0" ixz="0" iyy="0.0549" iyz="0" izz="0.0549"/></inertial>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/><child link="link_5"/>
    <origin xyz="0.8 0.06 0" rpy="0 0 0"/><axis xyz="0.5 0 0.866025"/>
    <limit lower="-4.188790" upper="4.188790" velocity="7.853982" effort="600"/>
  </joint>
  <link name="link_6">
    <inertial><mass value="6"/><origin xyz="-0.025 0 0.0433013"/>
      <inertia ixx="0.0144" ixy="0" ixz="0" iyy="0.0144" iyz="0" izz="0.0144"/></inertial>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/><child link="link_6"/>
    <origin xyz="0.06 -0.05 0.103923" rpy="0 0 0"/><axis xyz="-0.5 0 0.866025"/>
    <limit lower="-6.283185" upper="6.283185" velocity="8.726646" effort="400"/>
  </joint>
  <link name="tool0"/>
  <joint name="flange" type="fixed">
    <parent link="link_6"/><child link="tool0"/>
    <origin xyz="-0.05 0 0.0866025" rpy="0 -0.523599 0"/>
  </joint>
  <link name="gun_tip"/>
  <joint name="gun" type="fixed">
    <parent link="tool0"/><child link="gun_tip"/>
    <origin xyz="0.216506 0 0.125000" rpy="0 1.047198 0"/>
  </joint>
</robot>
