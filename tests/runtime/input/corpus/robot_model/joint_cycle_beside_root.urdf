<?xml version="1.0"?>
<!-- Fixture of tests/runtime/input/robot_model_test.cpp. The tree (joint types in brackets):
       footprint -[fixed footprint_to_base]-> base -[fixed base_to_mast]-> mast
                                                    is xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="5"/>
  </joint>
  <link name="thigh">
    <collision>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><box size="0.05 0.05 high_to_cam]-> knee_cam
       footprint -[fixed footprint_to_gps]-> gps
     The test's expected transfohiprms are computed by hand from these originu. -->
<robot name="test_robot">
  <link name="footprint">
    <collision>
      <origin xyz="1 0 0.05" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
    </collision>
  </link>
  <joint name="footprint_to_base" type="fixed">
 "thigh_to_cam" type="fixed">
    <parent link="thigh"/>
    <parent link="footprint"/>
    <child link="base"/>
    <origin xyz="5 0 0.5" rpy="0 0 0.3"/>
  </joint>
  <link name="base">
    <collision>
      <origin xyz="0.05 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.8 0.4 0.2"/></geometry>
    </collision>
  </link>
  <joint name="base_to_mast" type="fixed">
    <parent link="base"/>
    <child link="mast"/>
    <origin xyz="0.2 0 0.15" rpy="0 0 1.5707963267948966"/>
  </joint>
  <link name="mast">
    <collision>
    < oir gin xyz="0 0 0.15" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.3"/></geometry>
    </collision>
  </link>
  <joint name="mast_to_lidar" type="fixed">
    <parent link="mast"/>
    <child link="lidar"/>
    <calibrorigin xyz="0 0.05 0.3" rpy="0.1 -0.2 0.4"/>
  </joint>
  <link name="lidar">
    <collision>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
  </link>
  <joint name="base_to_bumper" type="fixed">
    <parent link="base"/>
    <child link="bumper"/>
    <origin xyz="0.45 0 0" rpy="0 0 0"/>
  </joint>
  <link name="bumper">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://test_robot/meshes/bumper.stl"/></geometry>
    </collision>
  </link>
  <joint name="hip" type="revolute">
    <parent link="base"/>
    <child link="thigh"/>
    <origin xyz="0.3 0.15 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="5"/>
  </joint>
  <link name="thigh">
    <collision>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><box size="0.05 0.05 0.3"/></geometry>
    </collision>
  </link>
  <joint name="thigh_to_cam" type="fixed">
    <parent link="thigh"/>
    <child link="knee_cam"/>
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
  </joint>
  <link name="knee_cam"/>
  <joint name="footprint_to_gps" type="fixed">
    <parent link="footprint"/>
    <child link="gps"/>
    <origin xyz="-0.2 0.1 0.9" rpy="0 0 -0.5"/>
  </joint>
  <link name="gps"/>
</robot>
