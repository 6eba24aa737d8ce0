<?xml version="1.0"?>
<!-- Shadow Dexterous Hand E3M5 (right), dexmani_warp's own description.
     Kinematics (joint origins, axes, limits, link masses and inertias) follow the public Shadow Hand
     description (Apache-2.0, Shadow Robot Company; dex-urdf shadow_hand_right.urdf), without the world,
     imu, ee and tip frames. 24 joints: WRJ2-1, FF/MF/RFJ4-1, LFJ5-1, THJ5-1. The distal joints J1 are
     tendon-coupled to J2 on the real hand; here they are independent joints (docs/hands.md).
     Collision geometry: capsules for phalanges, boxes for the palm, spheres at the knuckles.
     Joint order below is depth-first, siblings alphabetical (= Newton DOF order). -->
<robot name="shadow_right">
  <link name="forearm">
    <inertial>
      <origin xyz="0 0 0.09" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.0138" ixy="0.0" ixz="0.0" iyy="0.0138" iyz="0.0" izz="0.00744"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.005 0.075" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.15"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.01 0.165" rpy="0 0.785395 0"/>
      <geometry>
        <box size="0.07 0.07 0.07"/>
      </geometry>
    </collision>
  </link>
  <link name="wrist">
    <inertial>
      <origin xyz="0 0 0.029" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.000035" ixy="0.0" ixz="0.0" iyy="0.000064" iyz="0.0" izz="0.0000438"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 1.570796327 0"/>
      <geometry>
        <capsule radius="0.0135" height="0.03"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.021 0 0.011" rpy="0 0.7854 0"/>
      <geometry>
        <box size="0.027 0.018 0.01"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.026 0 0.01" rpy="0 -0.7854 0"/>
      <geometry>
        <box size="0.027 0.018 0.01"/>
      </geometry>
    </collision>
  </link>
  <link name="palm">
    <inertial>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0003581" ixy="0.0" ixz="0.0" iyy="0.0005287" iyz="0.0" izz="0.000191"/>
    </inertial>
    <collision>
      <origin xyz="0.011 0.0085 0.042" rpy="0 0 0"/>
      <geometry>
        <box size="0.062 0.007 0.09"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.002 -0.0035 0.042" rpy="0 0 0"/>
      <geometry>
        <box size="0.036 0.017 0.09"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.029 -0.0035 0.082" rpy="0 0 0"/>
      <geometry>
        <box size="0.026 0.017 0.01"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.0265 -0.001 0.07" rpy="0.2 0 0.25"/>
      <geometry>
        <box size="0.026 0.014 0.018"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.0315 -0.0085 0.005" rpy="0 0 0"/>
      <geometry>
        <box size="0.021 0.027 0.016"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.03 0 0.013" rpy="0 0 0"/>
      <geometry>
        <box size="0.02 0.024 0.032"/>
      </geometry>
    </collision>
  </link>
  <link name="ffknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="0.00000026" ixy="0.0" ixz="0.0" iyy="0.00000026" iyz="0.0" izz="0.00000032"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.008"/>
      </geometry>
    </collision>
  </link>
  <link name="ffproximal">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.030"/>
      <inertia ixx="0.0000098" ixy="0.0" ixz="0.0" iyy="0.00001" iyz="0.0" izz="0.0000018"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.009" height="0.035"/>
      </geometry>
    </collision>
  </link>
  <link name="ffmiddle">
    <inertial>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <mass value="0.017"/>
      <inertia ixx="0.0000026" ixy="0.0" ixz="0.0" iyy="0.0000027" iyz="0.0" izz="0.00000087"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.0085" height="0.016"/>
      </geometry>
    </collision>
  </link>
  <link name="ffdistal">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <mass value="0.12"/>
      <inertia ixx="0.0000094" ixy="0.0" ixz="0.0" iyy="0.000011" iyz="0.0" izz="0.0000053"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.016" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.008" height="0.016"/>
      </geometry>
    </collision>
  </link>
  <link name="lfmetacarpal">
    <inertial>
      <origin xyz="0.03174867647 0 0.02235294118" rpy="0 0.9599 0"/>
      <mass value="0.030"/>
      <inertia ixx="0.0000145" ixy="0.0" ixz="0.0" iyy="0.00001638" iyz="0.0" izz="0.000004272"/>
    </inertial>
    <collision>
      <origin xyz="0.026986375 0 0.019" rpy="0 0.9599 0"/>
      <geometry>
        <box size="0.018 0.024 0.04"/>
      </geometry>
    </collision>
  </link>
  <link name="lfknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="0.00000026" ixy="0.0" ixz="0.0" iyy="0.00000026" iyz="0.0" izz="0.00000032"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.008"/>
      </geometry>
    </collision>
  </link>
  <link name="lfproximal">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.030"/>
      <inertia ixx="0.0000098" ixy="0.0" ixz="0.0" iyy="0.00001" iyz="0.0" izz="0.0000018"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.009" height="0.035"/>
      </geometry>
    </collision>
  </link>
  <link name="lfmiddle">
    <inertial>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <mass value="0.017"/>
      <inertia ixx="0.0000026" ixy="0.0" ixz="0.0" iyy="0.0000027" iyz="0.0" izz="0.00000087"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.0085" height="0.016"/>
      </geometry>
    </collision>
  </link>
  <link name="lfdistal">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <mass value="0.12"/>
      <inertia ixx="0.0000094" ixy="0.0" ixz="0.0" iyy="0.000011" iyz="0.0" izz="0.0000053"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.016" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.008" height="0.016"/>
      </geometry>
    </collision>
  </link>
  <link name="mfknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="0.00000026" ixy="0.0" ixz="0.0" iyy="0.00000026" iyz="0.0" izz="0.00000032"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.008"/>
      </geometry>
    </collision>
  </link>
  <link name="mfproximal">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.030"/>
      <inertia ixx="0.0000098" ixy="0.0" ixz="0.0" iyy="0.00001" iyz="0.0" izz="0.0000018"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.009" height="0.035"/>
      </geometry>
    </collision>
  </link>
  <link name="mfmiddle">
    <inertial>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <mass value="0.017"/>
      <inertia ixx="0.0000026" ixy="0.0" ixz="0.0" iyy="0.0000027" iyz="0.0" izz="0.00000087"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.0085" height="0.016"/>
      </geometry>
    </collision>
  </link>
  <link name="mfdistal">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <mass value="0.12"/>
      <inertia ixx="0.0000094" ixy="0.0" ixz="0.0" iyy="0.000011" iyz="0.0" izz="0.0000053"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.016" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.008" height="0.016"/>
      </geometry>
    </collision>
  </link>
  <link name="rfknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="0.00000026" ixy="0.0" ixz="0.0" iyy="0.00000026" iyz="0.0" izz="0.00000032"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.008"/>
      </geometry>
    </collision>
  </link>
  <link name="rfproximal">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.030"/>
      <inertia ixx="0.0000098" ixy="0.0" ixz="0.0" iyy="0.00001" iyz="0.0" izz="0.0000018"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.009" height="0.035"/>
      </geometry>
    </collision>
  </link>
  <link name="rfmiddle">
    <inertial>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <mass value="0.017"/>
      <inertia ixx="0.0000026" ixy="0.0" ixz="0.0" iyy="0.0000027" iyz="0.0" izz="0.00000087"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.0085" height="0.016"/>
      </geometry>
    </collision>
  </link>
  <link name="rfdistal">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <mass value="0.12"/>
      <inertia ixx="0.0000094" ixy="0.0" ixz="0.0" iyy="0.000011" iyz="0.0" izz="0.0000053"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.016" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.008" height="0.016"/>
      </geometry>
    </collision>
  </link>
  <link name="thbase">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.010"/>
      <inertia ixx="0.00000016" ixy="0.0" ixz="0.0" iyy="0.00000016" iyz="0.0" izz="0.00000016"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.011"/>
      </geometry>
    </collision>
  </link>
  <link name="thproximal">
    <inertial>
      <origin xyz="0 0 0.019" rpy="0 0 0"/>
      <mass value="0.040"/>
      <inertia ixx="0.0000136" ixy="0.0" ixz="0.0" iyy="0.0000136" iyz="0.0" izz="0.00000313"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.019" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.012" height="0.02"/>
      </geometry>
    </collision>
  </link>
  <link name="thhub">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.005"/>
      <inertia ixx="0.000001" ixy="0.0" ixz="0.0" iyy="0.000001" iyz="0.0" izz="0.0000003"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.01"/>
      </geometry>
    </collision>
  </link>
  <link name="thmiddle">
    <inertial>
      <origin xyz="0 0 0.016" rpy="0 0 0"/>
      <mass value="0.020"/>
      <inertia ixx="0.0000051" ixy="0.0" ixz="0.0" iyy="0.0000051" iyz="0.0" izz="0.00000121"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.016" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.011" height="0.02"/>
      </geometry>
    </collision>
  </link>
  <link name="thdistal">
    <inertial>
      <origin xyz="0 0 0.01375" rpy="0 0 0"/>
      <mass value="0.16"/>
      <inertia ixx="0.000021" ixy="0.0" ixz="0.0" iyy="0.000022" iyz="0.0" izz="0.00001"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.018" rpy="0 0 0"/>
      <geometry>
        <capsule radius="0.0095" height="0.014"/>
      </geometry>
    </collision>
  </link>
  <joint name="WRJ2" type="revolute">
    <parent link="forearm"/>
    <child link="wrist"/>
    <origin xyz="0 -0.01 0.21301" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.523598775598" upper="0.174532925199" effort="10" velocity="2.0"/>
  </joint>
  <joint name="WRJ1" type="revolute">
    <parent link="wrist"/>
    <child link="palm"/>
    <origin xyz="0 0 0.034" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.698131700798" upper="0.488692190558" effort="30" velocity="2.0"/>
  </joint>
  <joint name="FFJ4" type="revolute">
    <parent link="palm"/>
    <child link="ffknuckle"/>
    <origin xyz="0.033 0 0.095" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.349065850399" upper="0.349065850399" effort="2" velocity="2.0"/>
  </joint>
  <joint name="FFJ3" type="revolute">
    <parent link="ffknuckle"/>
    <child link="ffproximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.261799387799" upper="1.57079632679" effort="2" velocity="2.0"/>
  </joint>
  <joint name="FFJ2" type="revolute">
    <parent link="ffproximal"/>
    <child link="ffmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.57079632679" effort="2" velocity="2.0"/>
  </joint>
  <joint name="FFJ1" type="revolute">
    <parent link="ffmiddle"/>
    <child link="ffdistal"/>
    <origin xyz="0 0 0.025" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.57079632679" effort="2" velocity="2.0"/>
  </joint>
  <joint name="LFJ5" type="revolute">
    <parent link="palm"/>
    <child link="lfmetacarpal"/>
    <origin xyz="-0.033 0 0.02071" rpy="0 -0.9599 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.785398163397" effort="2" velocity="2.0"/>
  </joint>
  <joint name="LFJ4" type="revolute">
    <parent link="lfmetacarpal"/>
    <child link="lfknuckle"/>
    <origin xyz="0.05397275 0 0.03779463" rpy="0 0.9599 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349065850399" upper="0.349065850399" effort="2" velocity="2.0"/>
  </joint>
  <joint name="LFJ3" type="revolute">
    <parent link="lfknuckle"/>
    <child link="lfproximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.261799387799" upper="1.57079632679" effort="2" velocity="2.0"/>
  </joint>
  <joint name="LFJ2" type="revolute">
    <parent link="lfproximal"/>
    <child link="lfmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.57079632679" effort="2" velocity="2.0"/>
  </joint>
  <joint name="LFJ1" type="revolute">
    <parent link="lfmiddle"/>
    <child link="lfdistal"/>
    <origin xyz="0 0 0.025" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.57079632679" effort="2" velocity="2.0"/>
  </joint>
  <joint name="MFJ4" type="revolute">
    <parent link="palm"/>
    <child link="mfknuckle"/>
    <origin xyz="0.011 0 0.099" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.349065850399" upper="0.349065850399" effort="2" velocity="2.0"/>
  </joint>
  <joint name="MFJ3" type="revolute">
    <parent link="mfknuckle"/>
    <child link="mfproximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.261799387799" upper="1.57079632679" effort="2" velocity="2.0"/>
  </joint>
  <joint name="MFJ2" type="revolute">
    <parent link="mfproximal"/>
    <child link="mfmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.57079632679" effort="2" velocity="2.0"/>
  </joint>
  <joint name="MFJ1" type="revolute">
    <parent link="mfmiddle"/>
    <child link="mfdistal"/>
    <origin xyz="0 0 0.025" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.57079632679" effort="2" velocity="2.0"/>
  </joint>
  <joint name="RFJ4" type="revolute">
    <parent link="palm"/>
    <child link="rfknuckle"/>
    <origin xyz="-0.011 0 0.095" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349065850399" upper="0.349065850399" effort="2" velocity="2.0"/>
  </joint>
  <joint name="RFJ3" type="revolute">
    <parent link="rfknuckle"/>
    <child link="rfproximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.261799387799" upper="1.57079632679" effort="2" velocity="2.0"/>
  </joint>
  <joint name="RFJ2" type="revolute">
    <parent link="rfproximal"/>
    <child link="rfmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.57079632679" effort="2" velocity="2.0"/>
  </joint>
  <joint name="RFJ1" type="revolute">
    <parent link="rfmiddle"/>
    <child link="rfdistal"/>
    <origin xyz="0 0 0.025" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.57079632679" effort="2" velocity="2.0"/>
  </joint>
  <joint name="THJ5" type="revolute">
    <parent link="palm"/>
    <child link="thbase"/>
    <origin xyz="0.034 -0.00858 0.029" rpy="-0.7853981634 0 -1.570796327"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.0471975512" upper="1.0471975512" effort="5.0" velocity="4.0"/>
  </joint>
  <joint name="THJ4" type="revolute">
    <parent link="thbase"/>
    <child link="thproximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="1.2217304764" effort="3" velocity="4.0"/>
  </joint>
  <joint name="THJ3" type="revolute">
    <parent link="thproximal"/>
    <child link="thhub"/>
    <origin xyz="0 0 0.038" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.209439510239" upper="0.209439510239" effort="2.0" velocity="4.0"/>
  </joint>
  <joint name="THJ2" type="revolute">
    <parent link="thhub"/>
    <child link="thmiddle"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.698131700798" upper="0.698131700798" effort="2.0" velocity="2.0"/>
  </joint>
  <joint name="THJ1" type="revolute">
    <parent link="thmiddle"/>
    <child link="thdistal"/>
    <origin xyz="0 0 0.032" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.261799387799" upper="1.57079632679" effort="1.0" velocity="4.0"/>
  </joint>
</robot>
