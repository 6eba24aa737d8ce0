<?xml version="1.0"?>
<!-- LEAP Hand (right), dexmani_warp's own description.
     Kinematics (joint origins, axes, limits, link masses and inertias) follow the public LEAP Hand
     description (MIT, Ananye Agarwal; dex-urdf leap_hand_right.urdf); names follow MuJoCo Menagerie's
     leap_hand. Collision geometry: boxes for the links, a capsule on each fingertip pad.
     Joint order below is depth-first, siblings alphabetical (= Newton DOF order). -->
<robot name="leap_right">
  <link name="palm">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.237"/>
      <inertia ixx="0.000354094" ixy="-0.000001193" ixz="-0.000002445" iyy="0.000260915" iyz="-0.000002905" izz="0.000529257"/>
    </inertial>
    <collision>
      <origin xyz="-0.009 -0.037 -0.011" rpy="0 0 0"/>
      <geometry>
        <box size="0.022 0.116 0.034"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.03 -0.035 -0.003" rpy="0 0 0"/>
      <geometry>
        <box size="0.02 0.12 0.03"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.048 -0.033 -0.0115" rpy="0 0 0"/>
      <geometry>
        <box size="0.024 0.116 0.046"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.078 -0.053 -0.0115" rpy="0 0 0"/>
      <geometry>
        <box size="0.044 0.052 0.046"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.066 -0.078 -0.0115" rpy="0 0 -0.2967"/>
      <geometry>
        <box size="0.058 0.02 0.046"/>
      </geometry>
    </collision>
  </link>
  <link name="if_bs">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.044"/>
      <inertia ixx="0.000011499" ixy="0.000003049" ixz="0.000000121" iyy="0.000007796" iyz="0.000000112" izz="0.000014759"/>
    </inertial>
    <collision>
      <origin xyz="-0.027 0.042 0.015" rpy="0 0 0"/>
      <geometry>
        <box size="0.028 0.04 0.02"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0.018 0.0147" rpy="0 0 0"/>
      <geometry>
        <box size="0.02 0.006 0.034"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.0262 0.02 0.0146" rpy="0 0 0"/>
      <geometry>
        <box size="0.034 0.006 0.02"/>
      </geometry>
    </collision>
  </link>
  <link name="if_px">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.032"/>
      <inertia ixx="0.000004798" ixy="0.000000012" ixz="0.000000004" iyy="0.000002862" iyz="0.000000011" izz="0.000004234"/>
    </inertial>
    <collision>
      <origin xyz="0.0075 -0.0002 -0.011" rpy="0 0 0"/>
      <geometry>
        <box size="0.034 0.026 0.022"/>
      </geometry>
    </collision>
  </link>
  <link name="if_md">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.037"/>
      <inertia ixx="0.000005542" ixy="-0.000000607" ixz="-0.000000017" iyy="0.000005727" iyz="-0.000000023" izz="0.000006682"/>
    </inertial>
    <collision>
      <origin xyz="0.0075 -0.035 0.015" rpy="0 0 0"/>
      <geometry>
        <box size="0.034 0.022 0.026"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.012 0.0145" rpy="0 0 0"/>
      <geometry>
        <box size="0.02 0.024 0.034"/>
      </geometry>
    </collision>
  </link>
  <link name="if_ds">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.016"/>
      <inertia ixx="0.000003368" ixy="0.000000115" ixz="0" iyy="0.000001556" iyz="0" izz="0.000002863"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.01 0.0145" rpy="0 0 0"/>
      <geometry>
        <box size="0.02 0.02 0.034"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.0008 -0.0348 0.0145" rpy="1.570796327 0 0"/>
      <geometry>
        <capsule radius="0.0105" height="0.0096"/>
      </geometry>
    </collision>
  </link>
  <link name="mf_bs">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.044"/>
      <inertia ixx="0.000011499" ixy="0.000003049" ixz="0.000000121" iyy="0.000007796" iyz="0.000000112" izz="0.000014759"/>
    </inertial>
    <collision>
      <origin xyz="-0.027 0.042 0.015" rpy="0 0 0"/>
      <geometry>
        <box size="0.028 0.04 0.02"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0.018 0.0147" rpy="0 0 0"/>
      <geometry>
        <box size="0.02 0.006 0.034"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.0262 0.02 0.0146" rpy="0 0 0"/>
      <geometry>
        <box size="0.034 0.006 0.02"/>
      </geometry>
    </collision>
  </link>
  <link name="mf_px">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.032"/>
      <inertia ixx="0.000004798" ixy="0.000000012" ixz="0.000000004" iyy="0.000002862" iyz="0.000000011" izz="0.000004234"/>
    </inertial>
    <collision>
      <origin xyz="0.0075 -0.0002 -0.011" rpy="0 0 0"/>
      <geometry>
        <box size="0.034 0.026 0.022"/>
      </geometry>
    </collision>
  </link>
  <link name="mf_md">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.037"/>
      <inertia ixx="0.000005542" ixy="-0.000000607" ixz="-0.000000017" iyy="0.000005727" iyz="-0.000000023" izz="0.000006682"/>
    </inertial>
    <collision>
      <origin xyz="0.0075 -0.035 0.015" rpy="0 0 0"/>
      <geometry>
        <box size="0.034 0.022 0.026"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.012 0.0145" rpy="0 0 0"/>
      <geometry>
        <box size="0.02 0.024 0.034"/>
      </geometry>
    </collision>
  </link>
  <link name="mf_ds">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.016"/>
      <inertia ixx="0.000003368" ixy="0.000000115" ixz="0" iyy="0.000001556" iyz="0" izz="0.000002863"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.01 0.0145" rpy="0 0 0"/>
      <geometry>
        <box size="0.02 0.02 0.034"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.0008 -0.0348 0.0145" rpy="1.570796327 0 0"/>
      <geometry>
        <capsule radius="0.0105" height="0.0096"/>
      </geometry>
    </collision>
  </link>
  <link name="rf_bs">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.044"/>
      <inertia ixx="0.000011499" ixy="0.000003049" ixz="0.000000121" iyy="0.000007796" iyz="0.000000112" izz="0.000014759"/>
    </inertial>
    <collision>
      <origin xyz="-0.027 0.042 0.015" rpy="0 0 0"/>
      <geometry>
        <box size="0.028 0.04 0.02"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0.018 0.0147" rpy="0 0 0"/>
      <geometry>
        <box size="0.02 0.006 0.034"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.0262 0.02 0.0146" rpy="0 0 0"/>
      <geometry>
        <box size="0.034 0.006 0.02"/>
      </geometry>
    </collision>
  </link>
  <link name="rf_px">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.032"/>
      <inertia ixx="0.000004798" ixy="0.000000012" ixz="0.000000004" iyy="0.000002862" iyz="0.000000011" izz="0.000004234"/>
    </inertial>
    <collision>
      <origin xyz="0.0075 -0.0002 -0.011" rpy="0 0 0"/>
      <geometry>
        <box size="0.034 0.026 0.022"/>
      </geometry>
    </collision>
  </link>
  <link name="rf_md">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.037"/>
      <inertia ixx="0.000005542" ixy="-0.000000607" ixz="-0.000000017" iyy="0.000005727" iyz="-0.000000023" izz="0.000006682"/>
    </inertial>
    <collision>
      <origin xyz="0.0075 -0.035 0.015" rpy="0 0 0"/>
      <geometry>
        <box size="0.034 0.022 0.026"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.012 0.0145" rpy="0 0 0"/>
      <geometry>
        <box size="0.02 0.024 0.034"/>
      </geometry>
    </collision>
  </link>
  <link name="rf_ds">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.016"/>
      <inertia ixx="0.000003368" ixy="0.000000115" ixz="0" iyy="0.000001556" iyz="0" izz="0.000002863"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.01 0.0145" rpy="0 0 0"/>
      <geometry>
        <box size="0.02 0.02 0.034"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.0008 -0.0348 0.0145" rpy="1.570796327 0 0"/>
      <geometry>
        <capsule radius="0.0105" height="0.0096"/>
      </geometry>
    </collision>
  </link>
  <link name="th_mp">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.032"/>
      <inertia ixx="0.000004798" ixy="0.000000012" ixz="0.000000004" iyy="0.000002862" iyz="0.000000011" izz="0.000004234"/>
    </inertial>
    <collision>
      <origin xyz="0.0075 -0.0002 -0.011" rpy="0 0 0"/>
      <geometry>
        <box size="0.034 0.026 0.022"/>
      </geometry>
    </collision>
  </link>
  <link name="th_bs">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.003"/>
      <inertia ixx="0.000000593" ixy="0" ixz="0" iyy="0.000000549" iyz="0" izz="0.000000224"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.0015" rpy="0 0 0"/>
      <geometry>
        <box size="0.018 0.033 0.004"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.015 -0.013" rpy="0 0 0"/>
      <geometry>
        <box size="0.014 0.004 0.02"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0.015 -0.013" rpy="0 0 0"/>
      <geometry>
        <box size="0.014 0.004 0.02"/>
      </geometry>
    </collision>
  </link>
  <link name="th_px">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.038"/>
      <inertia ixx="0.000008474" ixy="0.000000241" ixz="0.000000026" iyy="0.000003841" iyz="0.000000025" izz="0.000007679"/>
    </inertial>
    <collision>
      <origin xyz="0 0.0105 -0.014" rpy="0 0 0"/>
      <geometry>
        <box size="0.02 0.04 0.024"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0.042 -0.014" rpy="0 0 0"/>
      <geometry>
        <box size="0.014 0.02 0.034"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.0135 0.0175 -0.0117" rpy="0 0 0"/>
      <geometry>
        <box size="0.01 0.024 0.018"/>
      </geometry>
    </collision>
  </link>
  <link name="th_ds">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.049"/>
      <inertia ixx="0.000020372" ixy="-0.000000489" ixz="-0.00000003" iyy="0.000004336" iyz="-0.000000097" izz="0.000019845"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.0085 -0.015" rpy="0 0 0"/>
      <geometry>
        <box size="0.02 0.036 0.024"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.015 -0.0175 -0.0115" rpy="0 0 0"/>
      <geometry>
        <box size="0.008 0.024 0.018"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.0008 -0.0468 -0.0145" rpy="1.570796327 0 0"/>
      <geometry>
        <capsule radius="0.0105" height="0.0096"/>
      </geometry>
    </collision>
  </link>
  <joint name="if_mcp" type="revolute">
    <parent link="palm"/>
    <child link="if_bs"/>
    <origin xyz="-0.007 0.023 -0.0187" rpy="1.570796327 1.570796327 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.314" upper="2.23" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="if_rot" type="revolute">
    <parent link="if_bs"/>
    <child link="if_px"/>
    <origin xyz="-0.0122 0.0381 0.0145" rpy="-1.570796327 0 1.570796327"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.047" upper="1.047" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="if_pip" type="revolute">
    <parent link="if_px"/>
    <child link="if_md"/>
    <origin xyz="0.015 0.0143 -0.013" rpy="1.570796327 -1.570796327 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.506" upper="1.885" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="if_dip" type="revolute">
    <parent link="if_md"/>
    <child link="if_ds"/>
    <origin xyz="0 -0.0361 0.0002" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.366" upper="2.042" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="mf_mcp" type="revolute">
    <parent link="palm"/>
    <child link="mf_bs"/>
    <origin xyz="-0.0071 -0.0224 -0.0187" rpy="1.570796327 1.570796327 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.314" upper="2.23" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="mf_rot" type="revolute">
    <parent link="mf_bs"/>
    <child link="mf_px"/>
    <origin xyz="-0.0122 0.0381 0.0145" rpy="-1.570796327 0 1.570796327"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.047" upper="1.047" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="mf_pip" type="revolute">
    <parent link="mf_px"/>
    <child link="mf_md"/>
    <origin xyz="0.015 0.0143 -0.013" rpy="1.570796327 -1.570796327 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.506" upper="1.885" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="mf_dip" type="revolute">
    <parent link="mf_md"/>
    <child link="mf_ds"/>
    <origin xyz="0 -0.0361 0.0002" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.366" upper="2.042" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="rf_mcp" type="revolute">
    <parent link="palm"/>
    <child link="rf_bs"/>
    <origin xyz="-0.00709 -0.0678 -0.0187" rpy="1.570796327 1.570796327 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.314" upper="2.23" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="rf_rot" type="revolute">
    <parent link="rf_bs"/>
    <child link="rf_px"/>
    <origin xyz="-0.0122 0.0381 0.0145" rpy="-1.570796327 0 1.570796327"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.047" upper="1.047" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="rf_pip" type="revolute">
    <parent link="rf_px"/>
    <child link="rf_md"/>
    <origin xyz="0.015 0.0143 -0.013" rpy="1.570796327 -1.570796327 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.506" upper="1.885" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="rf_dip" type="revolute">
    <parent link="rf_md"/>
    <child link="rf_ds"/>
    <origin xyz="0 -0.03609 0.0002" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.366" upper="2.042" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="th_cmc" type="revolute">
    <parent link="palm"/>
    <child link="th_mp"/>
    <origin xyz="-0.0693 -0.0012 -0.0216" rpy="0 1.570796327 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.349" upper="2.094" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="th_axl" type="revolute">
    <parent link="th_mp"/>
    <child link="th_bs"/>
    <origin xyz="0 0.0143 -0.013" rpy="1.570796327 -1.570796327 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.47" upper="2.443" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="th_mcp" type="revolute">
    <parent link="th_bs"/>
    <child link="th_px"/>
    <origin xyz="0 0.0145 -0.017" rpy="-1.570796327 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.20" upper="1.90" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="th_ipl" type="revolute">
    <parent link="th_px"/>
    <child link="th_ds"/>
    <origin xyz="0 0.0466 0.0002" rpy="0 0 3.141592654"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.34" upper="1.88" effort="0.95" velocity="8.48"/>
  </joint>
</robot>
