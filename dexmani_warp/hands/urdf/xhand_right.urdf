<?xml version="1.0"?>
<!-- XHand1 (right, Robotera), dexmani_warp's own description.
     Kinematics (joint origins, axes, limits, link masses and inertias) follow the XHand URDF used by
     DexMani's real-robot stack (haoyangzhanglab/dexmani_real, Robotera SolidWorks export, no license:
     research use), without the massless cover ("back"), ee and tip frames. 12 joints.
     Collision geometry: capsules for the phalanges, boxes for the palm and the bend links.
     Joint order below is depth-first, siblings alphabetical (= Newton DOF order). -->
<robot name="xhand_right">
  <link name="palm">
    <inertial>
      <origin xyz="0.01003512634 -0.003668350564 0.05826952129" rpy="0 0 0"/>
      <mass value="0.53851506"/>
      <inertia ixx=".00064186" ixy="0.00000002" ixz="-0.00000217" iyy="0.00046434" iyz="0.00005134" izz="0.00027538"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.003 0.0525" rpy="0 0 0"/>
      <geometry>
        <box size="0.05 0.094 0.105"/>
      </geometry>
    </collision>
  </link>
  <link name="index_bend_link">
    <inertial>
      <origin xyz="-0.0007158511646 0.0001189975588 0.01119030149" rpy="0 0 0"/>
      <mass value="0.068721"/>
      <inertia ixx="0.00001643" ixy="0.00000000001" ixz="0.00000013" iyy="0.00001707" iyz="-0.00000011" izz="0.00000343"/>
    </inertial>
    <collision>
      <origin xyz="-0.003 0 0.012" rpy="0 0 0"/>
      <geometry>
        <box size="0.0255 0.016 0.031"/>
      </geometry>
    </collision>
  </link>
  <link name="index_link1">
    <inertial>
      <origin xyz="0.000632930513 0.0001330081066 0.03558687199" rpy="0 0 0"/>
      <mass value="0.06298297"/>
      <inertia ixx="0.00001686" ixy="0.00000000001" ixz="-0.00000019" iyy="0.00001738" iyz="-0.00000028" izz="0.0000032"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0385" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.009" height="0.038"/>
      </geometry>
    </collision>
  </link>
  <link name="index_link2">
    <inertial>
      <origin xyz="0.001199051902 -0.000248361662 0.02137898545" rpy="0 0 0"/>
      <mass value="0.01582395"/>
      <inertia ixx="0.00000283" ixy="0.00000000001" ixz="-0.00000007" iyy="0.00000277" iyz="-0.00000012" izz="0.00000085"/>
    </inertial>
    <collision>
      <origin xyz="0.001 0 0.017" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.009" height="0.032"/>
      </geometry>
    </collision>
  </link>
  <link name="mid_link1">
    <inertial>
      <origin xyz="0.0005304175921 3.580490837e-05 0.03327846712" rpy="0 0 0"/>
      <mass value="0.06298297"/>
      <inertia ixx="0.00001681" ixy="0.00000000001" ixz="-0.00000087" iyy="0.00001738" iyz="-0.00000028" izz="0.00000325"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0293" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.009" height="0.0566"/>
      </geometry>
    </collision>
  </link>
  <link name="mid_link2">
    <inertial>
      <origin xyz="0.001199051902 -0.000248361662 0.02137898545" rpy="0 0 0"/>
      <mass value="0.01582395"/>
      <inertia ixx="0.00000287" ixy="-0.00000001" ixz="-0.00000019" iyy="0.00000283" iyz="-0.00000012" izz="0.00000087"/>
    </inertial>
    <collision>
      <origin xyz="0.001 0 0.017" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.009" height="0.032"/>
      </geometry>
    </collision>
  </link>
  <link name="pinky_link1">
    <inertial>
      <origin xyz="0.0005304175921 3.580490836e-05 0.03327846712" rpy="0 0 0"/>
      <mass value="0.06298297"/>
      <inertia ixx="0.00001681" ixy="0.00000000001" ixz="-0.00000087" iyy="0.00001738" iyz="-0.00000028" izz="0.00000325"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0293" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.009" height="0.0566"/>
      </geometry>
    </collision>
  </link>
  <link name="pinky_link2">
    <inertial>
      <origin xyz="0.001199051902 -0.000248361662 0.02137898545" rpy="0 0 0"/>
      <mass value="0.01582395"/>
      <inertia ixx="0.00000287" ixy="-0.00000001" ixz="-0.00000019" iyy="0.00000283" iyz="-0.00000012" izz="0.00000087"/>
    </inertial>
    <collision>
      <origin xyz="0.001 0 0.017" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.009" height="0.032"/>
      </geometry>
    </collision>
  </link>
  <link name="ring_link1">
    <inertial>
      <origin xyz="0.0005304175921 3.580490836e-05 0.03327846712" rpy="0 0 0"/>
      <mass value="0.06298297"/>
      <inertia ixx="0.00001681" ixy="0.00000000001" ixz="-0.00000087" iyy="0.00001738" iyz="-0.00000028" izz="0.00000325"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0293" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.009" height="0.0566"/>
      </geometry>
    </collision>
  </link>
  <link name="ring_link2">
    <inertial>
      <origin xyz="0.001199051926 -0.0002483615596 0.02137898548" rpy="0 0 0"/>
      <mass value="0.01582395"/>
      <inertia ixx="0.00000287" ixy="-0.00000001" ixz="-0.00000019" iyy="0.00000283" iyz="-0.00000012" izz="0.00000087"/>
    </inertial>
    <collision>
      <origin xyz="0.001 0 0.017" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.009" height="0.032"/>
      </geometry>
    </collision>
  </link>
  <link name="thumb_bend_link">
    <inertial>
      <origin xyz="-0.001165344891 0.01443587999 5.406651832e-05" rpy="0 0 0"/>
      <mass value="0.01151453"/>
      <inertia ixx="0.00000155" ixy="-0.00000003" ixz="0.00000000001" iyy="0.00000062" iyz="0.00000007" izz="0.00000157"/>
    </inertial>
    <collision>
      <origin xyz="0 0.014 0.0004" rpy="0 0 0"/>
      <geometry>
        <box size="0.02 0.046 0.019"/>
      </geometry>
    </collision>
  </link>
  <link name="thumb_link1">
    <inertial>
      <origin xyz="-0.0003617650527 0.02876814856 0.001339296849" rpy="0 0 0"/>
      <mass value="0.1322853"/>
      <inertia ixx="0.00003665" ixy="-0.00000788" ixz="0.00000198" iyy="0.00001694" iyz="0.00000185" izz="0.00004358"/>
    </inertial>
    <collision>
      <origin xyz="0 0.028 0" rpy="1.570796327 0 0"/>
      <geometry>
        <capsule radius="0.011" height="0.0556"/>
      </geometry>
    </collision>
  </link>
  <link name="thumb_link2">
    <inertial>
      <origin xyz="-0.0008816042811 0.0225339955 0.0006145506445" rpy="0 0 0"/>
      <mass value="0.03516871"/>
      <inertia ixx="0.00000779" ixy="-0.00000002" ixz="0.00000034" iyy="0.0000035" iyz="-0.00000018" izz="0.00000896"/>
    </inertial>
    <collision>
      <origin xyz="0 0.0216 0.0015" rpy="1.570796327 0 0"/>
      <geometry>
        <capsule radius="0.0095" height="0.0402"/>
      </geometry>
    </collision>
  </link>
  <joint name="index_bend_joint" type="revolute">
    <parent link="palm"/>
    <child link="index_bend_link"/>
    <origin xyz="0.0065 0.0265 0.0899" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.174" upper="0.174" effort="0.4" velocity="14.38"/>
  </joint>
  <joint name="index_joint1" type="revolute">
    <parent link="index_bend_link"/>
    <child link="index_link1"/>
    <origin xyz="0 0 0.0178" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.919" effort="1.1" velocity="8.63"/>
  </joint>
  <joint name="index_joint2" type="revolute">
    <parent link="index_link1"/>
    <child link="index_link2"/>
    <origin xyz="0 0 0.0558" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.919" effort="0.4" velocity="14.38"/>
  </joint>
  <joint name="mid_joint1" type="revolute">
    <parent link="palm"/>
    <child link="mid_link1"/>
    <origin xyz="0.0065 0.004 0.1082" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.919" effort="1.1" velocity="8.63"/>
  </joint>
  <joint name="mid_joint2" type="revolute">
    <parent link="mid_link1"/>
    <child link="mid_link2"/>
    <origin xyz="0 0 0.0558" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.919" effort="0.4" velocity="14.38"/>
  </joint>
  <joint name="pinky_joint1" type="revolute">
    <parent link="palm"/>
    <child link="pinky_link1"/>
    <origin xyz="0.0065 -0.036 0.1022" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.919" effort="1.1" velocity="8.63"/>
  </joint>
  <joint name="pinky_joint2" type="revolute">
    <parent link="pinky_link1"/>
    <child link="pinky_link2"/>
    <origin xyz="0 0 0.0558" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.919" effort="0.4" velocity="14.38"/>
  </joint>
  <joint name="ring_joint1" type="revolute">
    <parent link="palm"/>
    <child link="ring_link1"/>
    <origin xyz="0.0065 -0.016 0.1052" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.919" effort="1.1" velocity="8.63"/>
  </joint>
  <joint name="ring_joint2" type="revolute">
    <parent link="ring_link1"/>
    <child link="ring_link2"/>
    <origin xyz="0 0 0.0558" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.919" effort="0.4" velocity="14.38"/>
  </joint>
  <joint name="thumb_bend_joint" type="revolute">
    <parent link="palm"/>
    <child link="thumb_bend_link"/>
    <origin xyz="0.0095 0.0228 0.0305" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0" upper="1.832" effort="1.1" velocity="8.63"/>
  </joint>
  <joint name="thumb_joint1" type="revolute">
    <parent link="thumb_bend_link"/>
    <child link="thumb_link1"/>
    <origin xyz="0.0083177 0.028599 -0.00178" rpy="0 0.2618 -0.0407"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.698" upper="1.745" effort="1.1" velocity="8.63"/>
  </joint>
  <joint name="thumb_joint2" type="revolute">
    <parent link="thumb_link1"/>
    <child link="thumb_link2"/>
    <origin xyz="0 0.0553 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.745" effort="0.4" velocity="14.38"/>
  </joint>
</robot>
