<?xml version="1.0"?>
<!-- A fixed-base tree with placeholder limits, made up for scara_pin (public domain): a torso joint carrying two
     two-joint arms, each ending in a one-joint finger. The limits are the placeholders humanoid and research URDFs
     ship (effort 1e4 to 1e9, velocity 50000), the masses and inertias plausible for a child-sized humanoid. -->
<robot name="placeholder_tree">
  <link name="base"/>
  <link name="torso"><inertial><origin xyz="0 0 0.2"/><mass value="8.0"/><inertia ixx="0.08" iyy="0.08" izz="0.08" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="torso_yaw" type="revolute"><parent link="base"/><child link="torso"/><origin xyz="0 0 0.5"/><axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="10000" velocity="50000"/></joint>
  <link name="left_upper_arm"><inertial><origin xyz="0 0 -0.12"/><mass value="1.2"/><inertia ixx="0.006" iyy="0.006" izz="0.006" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="left_shoulder" type="revolute"><parent link="torso"/><child link="left_upper_arm"/><origin xyz="0 0.15 0.35"/><axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="10000" velocity="50000"/></joint>
  <link name="left_forearm"><inertial><origin xyz="0 0 -0.1"/><mass value="0.6"/><inertia ixx="0.002" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="left_elbow" type="revolute"><parent link="left_upper_arm"/><child link="left_forearm"/><origin xyz="0 0 -0.25"/><axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="1e6" velocity="50000"/></joint>
  <link name="left_finger"><inertial><origin xyz="0.01 0 0"/><mass value="0.01"/><inertia ixx="2e-06" iyy="2e-06" izz="2e-06" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="left_finger_joint" type="revolute"><parent link="left_forearm"/><child link="left_finger"/><origin xyz="0 0 -0.2"/><axis xyz="1 0 0"/><limit lower="-1.5" upper="1.5" effort="1e9" velocity="50000"/></joint>
  <link name="right_upper_arm"><inertial><origin xyz="0 0 -0.12"/><mass value="1.2"/><inertia ixx="0.006" iyy="0.006" izz="0.006" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="right_shoulder" type="revolute"><parent link="torso"/><child link="right_upper_arm"/><origin xyz="0 -0.15 0.35"/><axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="10000" velocity="50000"/></joint>
  <link name="right_forearm"><inertial><origin xyz="0 0 -0.1"/><mass value="0.6"/><inertia ixx="0.002" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="right_elbow" type="revolute"><parent link="right_upper_arm"/><child link="right_forearm"/><origin xyz="0 0 -0.25"/><axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="1e6" velocity="50000"/></joint>
  <link name="right_finger"><inertial><origin xyz="0.01 0 0"/><mass value="0.01"/><inertia ixx="2e-06" iyy="2e-06" izz="2e-06" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="right_finger_joint" type="revolute"><parent link="right_forearm"/><child link="right_finger"/><origin xyz="0 0 -0.2"/><axis xyz="1 0 0"/><limit lower="-1.5" upper="1.5" effort="1e9" velocity="50000"/></joint>
</robot>
