<?xml version="1.0"?>
<!-- Allegro Hand v4 (right), dexmani_warp's own description.
     Kinematics (joint origins, axes, limits, link masses and inertias) follow the public Allegro Hand
     description (BSD, Wonik Robotics / SimLab; dex-urdf allegro_hand_right.urdf); names follow MuJoCo
     Menagerie's wonik_allegro. Collision geometry: one box per link, a capsule (r 12 mm) per fingertip. Vendor inertias that
     violate the triangle inequality are replaced by the solid-box inertia of the link's collider.
     Joint order below is depth-first, siblings alphabetical (= Newton DOF order). -->
<robot name="allegro_right">
  <link name="palm">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.4154"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/>
    </inertial>
    <collision>
      <origin xyz="-0.009 0 -0.023" rpy="0 0 0"/>
      <geometry>
        <box size="0.0414 0.112 0.0448"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.009 -0.0253 -0.0667" rpy="0 0 0"/>
      <geometry>
        <box size="0.0414 0.0538 0.0428"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.0093 -0.00557 -0.08874" rpy="0 0 0"/>
      <geometry>
        <box size="0.0414 0.072 0.013"/>
      </geometry>
    </collision>
  </link>
  <link name="ff_base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0119"/>
      <inertia ixx="1.01666658333e-06" ixy="0.0" ixz="0.0" iyy="6.47677333333e-07" iyz="0.0" izz="1.01666658333e-06"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0082" rpy="0 0 0"/>
      <geometry>
        <box size="0.0196 0.0275 0.0164"/>
      </geometry>
    </collision>
  </link>
  <link name="ff_proximal">
    <!-- vendor inertia violates the triangle inequality: solid-box inertia of the collider, vendor mass -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.065"/>
      <inertia ixx="1.98914e-05" ixy="0" ixz="0" iyy="1.78759e-05" iyz="0" izz="6.17722e-06"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.027" rpy="0 0 0"/>
      <geometry>
        <box size="0.0196 0.0275 0.054"/>
      </geometry>
    </collision>
  </link>
  <link name="ff_medial">
    <!-- vendor inertia violates the triangle inequality: solid-box inertia of the collider, vendor mass -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0355"/>
      <inertia ixx="6.59948e-06" ixy="0" ixz="0" iyy="5.49871e-06" iyz="0" izz="3.37371e-06"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0192" rpy="0 0 0"/>
      <geometry>
        <box size="0.0196 0.0275 0.0384"/>
      </geometry>
    </collision>
  </link>
  <link name="ff_distal">
    <inertial>
      <origin xyz="0 0 0.01335" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="1e-5" ixy="0.0" ixz="0.0" iyy="2e-5" iyz="0.0" izz="2e-5"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0047" rpy="0 0 0"/>
      <geometry>
        <box size="0.0196 0.0269 0.022"/>
      </geometry>
    </collision>
  </link>
  <link name="ff_tip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0168"/>
      <inertia ixx="9.68e-07" ixy="0" ixz="0" iyy="9.68e-07" iyz="0" izz="9.68e-07"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.014" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.012" height="0.004"/>
      </geometry>
    </collision>
  </link>
  <link name="mf_base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.005"/>
      <inertia ixx="5.1458e-05" ixy="0" ixz="0" iyy="5.1458e-05" iyz="0" izz="6.125e-05"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0082" rpy="0 0 0"/>
      <geometry>
        <box size="0.0196 0.0275 0.0164"/>
      </geometry>
    </collision>
  </link>
  <link name="mf_proximal">
    <!-- vendor inertia violates the triangle inequality: solid-box inertia of the collider, vendor mass -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.065"/>
      <inertia ixx="1.98914e-05" ixy="0" ixz="0" iyy="1.78759e-05" iyz="0" izz="6.17722e-06"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.027" rpy="0 0 0"/>
      <geometry>
        <box size="0.0196 0.0275 0.054"/>
      </geometry>
    </collision>
  </link>
  <link name="mf_medial">
    <!-- vendor inertia violates the triangle inequality: solid-box inertia of the collider, vendor mass -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0355"/>
      <inertia ixx="6.59948e-06" ixy="0" ixz="0" iyy="5.49871e-06" iyz="0" izz="3.37371e-06"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0192" rpy="0 0 0"/>
      <geometry>
        <box size="0.0196 0.0275 0.0384"/>
      </geometry>
    </collision>
  </link>
  <link name="mf_distal">
    <!-- vendor inertia violates the triangle inequality: solid-box inertia of the collider, vendor mass -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0388"/>
      <inertia ixx="3.90461e-06" ixy="0" ixz="0" iyy="2.80705e-06" iyz="0" izz="3.58179e-06"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0047" rpy="0 0 0"/>
      <geometry>
        <box size="0.0196 0.0269 0.022"/>
      </geometry>
    </collision>
  </link>
  <link name="mf_tip">
    <!-- vendor inertia violates the triangle inequality: solid-box inertia of the collider, vendor mass -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0096"/>
      <inertia ixx="1.088e-06" ixy="0" ixz="0" iyy="1.088e-06" iyz="0" izz="9.216e-07"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.014" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.012" height="0.004"/>
      </geometry>
    </collision>
  </link>
  <link name="rf_base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.005"/>
      <inertia ixx="5.1458e-05" ixy="0" ixz="0" iyy="5.1458e-05" iyz="0" izz="6.125e-05"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0082" rpy="0 0 0"/>
      <geometry>
        <box size="0.0196 0.0275 0.0164"/>
      </geometry>
    </collision>
  </link>
  <link name="rf_proximal">
    <!-- vendor inertia violates the triangle inequality: solid-box inertia of the collider, vendor mass -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.065"/>
      <inertia ixx="1.98914e-05" ixy="0" ixz="0" iyy="1.78759e-05" iyz="0" izz="6.17722e-06"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.027" rpy="0 0 0"/>
      <geometry>
        <box size="0.0196 0.0275 0.054"/>
      </geometry>
    </collision>
  </link>
  <link name="rf_medial">
    <!-- vendor inertia violates the triangle inequality: solid-box inertia of the collider, vendor mass -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0355"/>
      <inertia ixx="6.59948e-06" ixy="0" ixz="0" iyy="5.49871e-06" iyz="0" izz="3.37371e-06"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0192" rpy="0 0 0"/>
      <geometry>
        <box size="0.0196 0.0275 0.0384"/>
      </geometry>
    </collision>
  </link>
  <link name="rf_distal">
    <!-- vendor inertia violates the triangle inequality: solid-box inertia of the collider, vendor mass -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0096"/>
      <inertia ixx="9.66088e-07" ixy="0" ixz="0" iyy="6.94528e-07" iyz="0" izz="8.86216e-07"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0047" rpy="0 0 0"/>
      <geometry>
        <box size="0.0196 0.0269 0.022"/>
      </geometry>
    </collision>
  </link>
  <link name="rf_tip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0168"/>
      <inertia ixx="9.68e-07" ixy="0" ixz="0" iyy="9.68e-07" iyz="0" izz="9.68e-07"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.014" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.012" height="0.004"/>
      </geometry>
    </collision>
  </link>
  <link name="th_base">
    <!-- vendor inertia violates the triangle inequality: solid-box inertia of the collider, vendor mass -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0176"/>
      <inertia ixx="4.73183e-06" ixy="0" ixz="0" iyy="4.91611e-06" iyz="0" izz="3.57521e-06"/>
    </inertial>
    <collision>
      <origin xyz="-0.0179 0.009 0.0145" rpy="0 0 0"/>
      <geometry>
        <box size="0.0358 0.034 0.0455"/>
      </geometry>
    </collision>
  </link>
  <link name="th_proximal">
    <!-- vendor inertia violates the triangle inequality: solid-box inertia of the collider, vendor mass -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0119"/>
      <inertia ixx="1.06063e-06" ixy="0" ixz="0" iyy="6.91638e-07" iyz="0" izz="1.13091e-06"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.00885" rpy="0 0 0"/>
      <geometry>
        <box size="0.0196 0.0275 0.0177"/>
      </geometry>
    </collision>
  </link>
  <link name="th_medial">
    <!-- vendor inertia violates the triangle inequality: solid-box inertia of the collider, vendor mass -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.038"/>
      <inertia ixx="1.0761e-05" ixy="0" ixz="0" iyy="9.58271e-06" iyz="0" izz="3.6113e-06"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0257" rpy="0 0 0"/>
      <geometry>
        <box size="0.0196 0.0275 0.0514"/>
      </geometry>
    </collision>
  </link>
  <link name="th_distal">
    <!-- vendor inertia violates the triangle inequality: solid-box inertia of the collider, vendor mass -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0388"/>
      <inertia ixx="7.51301e-06" ixy="0" ixz="0" iyy="6.41545e-06" iyz="0" izz="3.58179e-06"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.01125" rpy="0 0 0"/>
      <geometry>
        <box size="0.0196 0.0269 0.04"/>
      </geometry>
    </collision>
  </link>
  <link name="th_tip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0168"/>
      <inertia ixx="9.68e-07" ixy="0" ixz="0" iyy="9.68e-07" iyz="0" izz="9.68e-07"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.014" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.012" height="0.004"/>
      </geometry>
    </collision>
  </link>
  <joint name="ffj0" type="revolute">
    <parent link="palm"/>
    <child link="ff_base"/>
    <origin xyz="0 0.0435 -0.001542" rpy="-0.08726646255 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.47" upper="0.47" effort="10" velocity="3.14"/>
  </joint>
  <joint name="ffj1" type="revolute">
    <parent link="ff_base"/>
    <child link="ff_proximal"/>
    <origin xyz="0 0 0.0164" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.196" upper="1.61" effort="10" velocity="3.14"/>
  </joint>
  <joint name="ffj2" type="revolute">
    <parent link="ff_proximal"/>
    <child link="ff_medial"/>
    <origin xyz="0 0 0.054" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.174" upper="1.709" effort="10" velocity="3.14"/>
  </joint>
  <joint name="ffj3" type="revolute">
    <parent link="ff_medial"/>
    <child link="ff_distal"/>
    <origin xyz="0 0 0.0384" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.227" upper="1.618" effort="10" velocity="3.14"/>
  </joint>
  <joint name="ff_tip_joint" type="fixed">
    <parent link="ff_distal"/>
    <child link="ff_tip"/>
    <origin xyz="0 0 0.0387" rpy="0 0 0"/>
  </joint>
  <joint name="mfj0" type="revolute">
    <parent link="palm"/>
    <child link="mf_base"/>
    <origin xyz="0 0 0.0007" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.47" upper="0.47" effort="10" velocity="3.14"/>
  </joint>
  <joint name="mfj1" type="revolute">
    <parent link="mf_base"/>
    <child link="mf_proximal"/>
    <origin xyz="0 0 0.0164" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.196" upper="1.61" effort="10" velocity="3.14"/>
  </joint>
  <joint name="mfj2" type="revolute">
    <parent link="mf_proximal"/>
    <child link="mf_medial"/>
    <origin xyz="0 0 0.054" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.174" upper="1.709" effort="10" velocity="3.14"/>
  </joint>
  <joint name="mfj3" type="revolute">
    <parent link="mf_medial"/>
    <child link="mf_distal"/>
    <origin xyz="0 0 0.0384" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.227" upper="1.618" effort="10" velocity="3.14"/>
  </joint>
  <joint name="mf_tip_joint" type="fixed">
    <parent link="mf_distal"/>
    <child link="mf_tip"/>
    <origin xyz="0 0 0.0387" rpy="0 0 0"/>
  </joint>
  <joint name="rfj0" type="revolute">
    <parent link="palm"/>
    <child link="rf_base"/>
    <origin xyz="0 -0.0435 -0.001542" rpy="0.08726646255 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.47" upper="0.47" effort="10" velocity="3.14"/>
  </joint>
  <joint name="rfj1" type="revolute">
    <parent link="rf_base"/>
    <child link="rf_proximal"/>
    <origin xyz="0 0 0.0164" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.196" upper="1.61" effort="10" velocity="3.14"/>
  </joint>
  <joint name="rfj2" type="revolute">
    <parent link="rf_proximal"/>
    <child link="rf_medial"/>
    <origin xyz="0 0 0.054" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.174" upper="1.709" effort="10" velocity="3.14"/>
  </joint>
  <joint name="rfj3" type="revolute">
    <parent link="rf_medial"/>
    <child link="rf_distal"/>
    <origin xyz="0 0 0.0384" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.227" upper="1.618" effort="10" velocity="3.14"/>
  </joint>
  <joint name="rf_tip_joint" type="fixed">
    <parent link="rf_distal"/>
    <child link="rf_tip"/>
    <origin xyz="0 0 0.0387" rpy="0 0 0"/>
  </joint>
  <joint name="thj0" type="revolute">
    <parent link="palm"/>
    <child link="th_base"/>
    <origin xyz="-0.0182 0.019333 -0.045987" rpy="0 -1.658062788 -1.570796327"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0.263" upper="1.396" effort="10" velocity="3.14"/>
  </joint>
  <joint name="thj1" type="revolute">
    <parent link="th_base"/>
    <child link="th_proximal"/>
    <origin xyz="-0.027 0.005 0.0399" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.105" upper="1.163" effort="10" velocity="3.14"/>
  </joint>
  <joint name="thj2" type="revolute">
    <parent link="th_proximal"/>
    <child link="th_medial"/>
    <origin xyz="0 0 0.0177" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.189" upper="1.644" effort="10" velocity="3.14"/>
  </joint>
  <joint name="thj3" type="revolute">
    <parent link="th_medial"/>
    <child link="th_distal"/>
    <origin xyz="0 0 0.0514" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.162" upper="1.719" effort="10" velocity="3.14"/>
  </joint>
  <joint name="th_tip_joint" type="fixed">
    <parent link="th_distal"/>
    <child link="th_tip"/>
    <origin xyz="0 0 0.0543" rpy="0 0 0"/>
  </joint>
</robot>
