<?xml version="1.0"?>
<!-- two-wheel differential drive with a ball caster; base origin = axle centre -->
<robot name="diffbot">
  <link name="base_link">
    <inertial><origin xyz="-0.04 0 0.05"/><mass value="8.0"/>
      <inertia ixx="0.05173333333333333" ixy="0" ixz="0" iyy="0.11333333333333336" iyz="0" izz="0.15173333333333336"/></inertial>
    <visual><origin xyz="-0.04 0 0.05"/>
      <geometry><box size="0.4 0.26 0.1"/></geometry></visual>
    <collision><origin xyz="-0.04 0 0.05"/>
      <geometry><box size="0.4 0.26 0.1"/></geometry></collision>
  </link>
  <link name="left_wheel">
    <inertial><origin xyz="0 0 0" rpy="1.5707963 0 0"/><mass value="0.4"/>
      <inertia ixx="0.00028000000000000003" ixy="0" ixz="0" iyy="0.00028000000000000003" iyz="0" izz="0.0005000000000000001"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.05" length="0.03"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.05" length="0.03"/></geometry></collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/><child link="left_wheel"/>
    <origin xyz="0 0.15 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
  </joint>
  <link name="right_wheel">
    <inertial><origin xyz="0 0 0" rpy="1.5707963 0 0"/><mass value="0.4"/>
      <inertia ixx="0.00028000000000000003" ixy="0" ixz="0" iyy="0.00028000000000000003" iyz="0" izz="0.0005000000000000001"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.05" length="0.03"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.05" length="0.03"/></geometry></collision>
  </link>
  <joint name="right_wheel_joint" type="continuous">
    <parent link="base_link"/><child link="right_wheel"/>
    <origin xyz="0 -0.15 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
  </joint>
  <link name="caster">
    <inertial><origin xyz="0 0 0"/><mass value="0.2"/>
      <inertia ixx="5.000000000000002e-05" ixy="0" ixz="0" iyy="5.000000000000002e-05" iyz="0" izz="5.000000000000002e-05"/></inertial>
    <visual><geometry><sphere radius="0.025"/></geometry></visual>
    <collision><geometry><sphere radius="0.025"/></geometry></collision>
  </link>
  <joint name="caster_joint" type="fixed">
    <parent link="base_link"/><child link="caster"/>
    <origin xyz="-0.16 0 -0.025"/>
  </joint>
</robot>
