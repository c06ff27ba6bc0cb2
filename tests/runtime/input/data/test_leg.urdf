<?xml version="1.0"?>
<!-- Fixture of tests/runtime/input/joint_model_test.cpp and runtime_pipeline_leg_filter_e2e: a
     base box with one two-joint leg (the expected poses are computed by hand from these origins).
       base -[fixed base_to_mount]-> hip_mount -[revolute hip, axis y]-> thigh
       thigh -[revolute knee, axis y]-> shank -[fixed shank_to_foot]-> foot
       base -[fixed base_to_lidar]-> lidar (no collision)
     hip at (0.3, 0.2, 0) in base; thigh and shank 0.3 m long, hanging along -z at q = 0. -->
<robot name="test_leg">
  <link name="base">
    <collision>
      <geometry><box size="0.4 0.2 0.1"/></geometry>
    </collision>
  </link>
  <joint name="base_to_mount" type="fixed">
    <parent link="base"/>
    <child link="hip_mount"/>
    <origin xyz="0.3 0.2 0" rpy="0 0 0"/>
  </joint>
  <link name="hip_mount"/>
  <joint name="hip" type="revolute">
    <parent link="hip_mount"/>
    <child link="thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.2" upper="3.2" effort="10" velocity="10"/>
  </joint>
  <link name="thigh">
    <collision>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.3"/></geometry>
    </collision>
  </link>
  <joint name="knee" type="revolute">
    <parent link="thigh"/>
    <child link="shank"/>
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.2" upper="3.2" effort="10" velocity="10"/>
  </joint>
  <link name="shank"/>
  <joint name="shank_to_foot" type="fixed">
    <parent link="shank"/>
    <child link="foot"/>
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
  </joint>
  <link name="foot">
    <collision>
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
  </link>
  <joint name="base_to_lidar" type="fixed">
    <parent link="base"/>
    <child link="lidar"/>
    <origin xyz="0.6 0 0.3" rpy="0 0 0"/>
  </joint>
  <link name="lidar"/>
</robot>
