<?xml version="1.0"?>
<!--
  Shadow Dexterous Hand, right hand (prefix rh_): kinematic and inertial model.

  This file was written from scratch by this project from published kinematic
  data (joint origins, axes, limits, masses, centres of mass and inertias of the
  Shadow Dexterous Hand as documented in docs/spec/grasp-controllers.md,
  section 3). It contains no third-party mesh files and is not generated from
  any third-party xacro. All geometry (visual and collision) is made of URDF
  primitives (box, cylinder) sized to the real hand.

  Frame conventions (world coincides with rh_forearm, identity joint rh_world_joint):
    +z  along the forearm, palm and fingers (wrist z = 0.21301, palm origin
        z = 0.24701, knuckles z = 0.342 to 0.346, fingertips z = 0.430 to 0.442 at q = 0)
    -y  palm (front) side; positive flexion (J1, J2, J3, THJ1, THJ2) curls toward -y
    +x  radial side (thumb and first finger); FF x = +0.033, MF +0.011,
        RF -0.011, LF -0.033, thumb base x = +0.034
  Every link frame origin is its parent joint location. Fingertip frames
  (rh_xxtip) are 26 mm beyond J1; rh_thtip is 27.5 mm beyond THJ1.
  Phalanx collision cylinders lie along the link z axis, centred at half the
  phalanx length.

  Document order: 33 links, 32 joints (24 revolute, 8 fixed). The revolute
  joints appear in model q order (1-based):
     1 rh_WRJ2   2 rh_WRJ1
     3 rh_FFJ4   4 rh_FFJ3   5 rh_FFJ2   6 rh_FFJ1
     7 rh_MFJ4   8 rh_MFJ3   9 rh_MFJ2  10 rh_MFJ1
    11 rh_RFJ4  12 rh_RFJ3  13 rh_RFJ2  14 rh_RFJ1
    15 rh_LFJ5  16 rh_LFJ4  17 rh_LFJ3  18 rh_LFJ2  19 rh_LFJ1
    20 rh_THJ5  21 rh_THJ4  22 rh_THJ3  23 rh_THJ2  24 rh_THJ1
  Fixed joints (no q entry): rh_world_joint, rh_ee_fixed_joint, rh_palm_to_imu,
  rh_FFtip, rh_MFtip, rh_RFtip, rh_LFtip, rh_thtip.
  Each joint is written right after its child link, so that both the link
  order and the joint order follow the tree walk.

  Notes:
    The hardware couples J1 and J2 of FF, MF, RF and LF (J0 = J1 + J2); this
    model treats them as independent joints (no mimic tags).
    The tip links carry a 1 g point mass with zero inertia and deliberately
    have no origin element inside their inertial: a URDF parser must default
    it to the identity.
    rh_manipulator and rh_imu have no inertial; world has no inertial.
    The dynamics damping values are the nominal URDF ones; the controllers
    ignore them.
-->
<robot name="shadow_hand_right">

  <material name="shadow_dark_grey"><color rgba="0.25 0.25 0.27 1.0"/></material>
  <material name="shadow_grey"><color rgba="0.55 0.55 0.58 1.0"/></material>
  <material name="shadow_black"><color rgba="0.08 0.08 0.08 1.0"/></material>

  <!-- Root frame; coincides with rh_forearm. -->
  <link name="world"/>
  <!-- Forearm (motor housing): cylinder 0 < z < 0.2, wrist at z = 0.21301. -->
  <link name="rh_forearm">
    <inertial>
      <origin xyz="0 0 0.09" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.0138" ixy="0" ixz="0" iyy="0.0138" iyz="0" izz="0.00744"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.2"/></geometry>
      <material name="shadow_dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.2"/></geometry>
    </collision>
  </link>
  <joint name="rh_world_joint" type="fixed">
    <parent link="world"/>
    <child link="rh_forearm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- Wrist: WRJ2 (radial/ulnar deviation) to WRJ1 (flexion/extension), 34 mm. -->
  <link name="rh_wrist">
    <inertial>
      <origin xyz="0 0 0.029" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="3.5e-5" ixy="0" ixz="0" iyy="6.4e-5" iyz="0" izz="4.38e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.017" rpy="0 0 0"/>
      <geometry><box size="0.045 0.03 0.03"/></geometry>
      <material name="shadow_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.017" rpy="0 0 0"/>
      <geometry><box size="0.045 0.03 0.03"/></geometry>
    </collision>
  </link>
  <joint name="rh_WRJ2" type="revolute">
    <parent link="rh_forearm"/>
    <child link="rh_wrist"/>
    <origin xyz="0 -0.010 0.21301" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.5235987755982988" upper="0.17453292519943295" effort="10" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- Palm: box -0.022 < x < 0.044, 0.002 < z < 0.092 (knuckles at z = 0.095); the ulnar strip x < -0.022 is the LF metacarpal. -->
  <link name="rh_palm">
    <inertial>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="3.581e-4" ixy="0" ixz="0" iyy="5.287e-4" iyz="0" izz="1.91e-4"/>
    </inertial>
    <visual>
      <origin xyz="0.011 0 0.047" rpy="0 0 0"/>
      <geometry><box size="0.066 0.022 0.09"/></geometry>
      <material name="shadow_grey"/>
    </visual>
    <collision>
      <origin xyz="0.011 0 0.047" rpy="0 0 0"/>
      <geometry><box size="0.066 0.022 0.09"/></geometry>
    </collision>
  </link>
  <joint name="rh_WRJ1" type="revolute">
    <parent link="rh_wrist"/>
    <child link="rh_palm"/>
    <origin xyz="0 0 0.034" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6981317007977318" upper="0.4886921905584123" effort="30" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- End-effector frame, 50 mm above the palm origin. -->
  <link name="rh_manipulator"/>
  <joint name="rh_ee_fixed_joint" type="fixed">
    <parent link="rh_palm"/>
    <child link="rh_manipulator"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
  </joint>

  <!-- Palm IMU frame. -->
  <link name="rh_imu"/>
  <joint name="rh_palm_to_imu" type="fixed">
    <parent link="rh_palm"/>
    <child link="rh_imu"/>
    <origin xyz="0.01785 0.00765 0.049125" rpy="-1.5707963 3.141592 0"/>
  </joint>

  <!-- ===== FF ===== -->
  <!-- FF knuckle: J4 (abduction) and J3 (flexion) share this point. -->
  <link name="rh_ffknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="2.6e-7" ixy="0" ixz="0" iyy="2.6e-7" iyz="0" izz="3.2e-7"/>
    </inertial>
  </link>
  <joint name="rh_FFJ4" type="revolute">
    <parent link="rh_palm"/>
    <child link="rh_ffknuckle"/>
    <origin xyz="0.033 0 0.095" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.3490658503988659" upper="0.3490658503988659" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- FF proximal phalanx: 45 mm, J3 to J2. -->
  <link name="rh_ffproximal">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.030"/>
      <inertia ixx="9.8e-6" ixy="0" ixz="0" iyy="1.0e-5" iyz="0" izz="1.8e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.045"/></geometry>
      <material name="shadow_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.045"/></geometry>
    </collision>
  </link>
  <joint name="rh_FFJ3" type="revolute">
    <parent link="rh_ffknuckle"/>
    <child link="rh_ffproximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.2617993877991494" upper="1.5707963267948966" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- FF middle phalanx: 25 mm, J2 to J1. -->
  <link name="rh_ffmiddle">
    <inertial>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <mass value="0.017"/>
      <inertia ixx="2.6e-6" ixy="0" ixz="0" iyy="2.7e-6" iyz="0" izz="8.7e-7"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.025"/></geometry>
      <material name="shadow_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.025"/></geometry>
    </collision>
  </link>
  <joint name="rh_FFJ2" type="revolute">
    <parent link="rh_ffproximal"/>
    <child link="rh_ffmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5707963267948966" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- FF distal phalanx: 26 mm, J1 to the tip. -->
  <link name="rh_ffdistal">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="9.4e-7" ixy="0" ixz="0" iyy="1.1e-6" iyz="0" izz="5.3e-7"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.013" rpy="0 0 0"/>
      <geometry><cylinder radius="0.008" length="0.026"/></geometry>
      <material name="shadow_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.013" rpy="0 0 0"/>
      <geometry><cylinder radius="0.008" length="0.026"/></geometry>
    </collision>
  </link>
  <joint name="rh_FFJ1" type="revolute">
    <parent link="rh_ffmiddle"/>
    <child link="rh_ffdistal"/>
    <origin xyz="0 0 0.025" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5707963267948966" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- FF fingertip frame, 26 mm beyond J1 (no inertial origin on purpose). -->
  <link name="rh_fftip">
    <inertial>
      <mass value="0.001"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="rh_FFtip" type="fixed">
    <parent link="rh_ffdistal"/>
    <child link="rh_fftip"/>
    <origin xyz="0 0 0.026" rpy="0 0 0"/>
  </joint>

  <!-- ===== MF ===== -->
  <!-- MF knuckle: J4 (abduction) and J3 (flexion) share this point. -->
  <link name="rh_mfknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="2.6e-7" ixy="0" ixz="0" iyy="2.6e-7" iyz="0" izz="3.2e-7"/>
    </inertial>
  </link>
  <joint name="rh_MFJ4" type="revolute">
    <parent link="rh_palm"/>
    <child link="rh_mfknuckle"/>
    <origin xyz="0.011 0 0.099" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.3490658503988659" upper="0.3490658503988659" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- MF proximal phalanx: 45 mm, J3 to J2. -->
  <link name="rh_mfproximal">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.030"/>
      <inertia ixx="9.8e-6" ixy="0" ixz="0" iyy="1.0e-5" iyz="0" izz="1.8e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.045"/></geometry>
      <material name="shadow_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.045"/></geometry>
    </collision>
  </link>
  <joint name="rh_MFJ3" type="revolute">
    <parent link="rh_mfknuckle"/>
    <child link="rh_mfproximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.2617993877991494" upper="1.5707963267948966" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- MF middle phalanx: 25 mm, J2 to J1. -->
  <link name="rh_mfmiddle">
    <inertial>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <mass value="0.017"/>
      <inertia ixx="2.6e-6" ixy="0" ixz="0" iyy="2.7e-6" iyz="0" izz="8.7e-7"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.025"/></geometry>
      <material name="shadow_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.025"/></geometry>
    </collision>
  </link>
  <joint name="rh_MFJ2" type="revolute">
    <parent link="rh_mfproximal"/>
    <child link="rh_mfmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5707963267948966" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- MF distal phalanx: 26 mm, J1 to the tip. -->
  <link name="rh_mfdistal">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="9.4e-7" ixy="0" ixz="0" iyy="1.1e-6" iyz="0" izz="5.3e-7"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.013" rpy="0 0 0"/>
      <geometry><cylinder radius="0.008" length="0.026"/></geometry>
      <material name="shadow_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.013" rpy="0 0 0"/>
      <geometry><cylinder radius="0.008" length="0.026"/></geometry>
    </collision>
  </link>
  <joint name="rh_MFJ1" type="revolute">
    <parent link="rh_mfmiddle"/>
    <child link="rh_mfdistal"/>
    <origin xyz="0 0 0.025" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5707963267948966" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- MF fingertip frame, 26 mm beyond J1 (no inertial origin on purpose). -->
  <link name="rh_mftip">
    <inertial>
      <mass value="0.001"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="rh_MFtip" type="fixed">
    <parent link="rh_mfdistal"/>
    <child link="rh_mftip"/>
    <origin xyz="0 0 0.026" rpy="0 0 0"/>
  </joint>

  <!-- ===== RF ===== -->
  <!-- RF knuckle: J4 (abduction) and J3 (flexion) share this point. -->
  <link name="rh_rfknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="2.6e-7" ixy="0" ixz="0" iyy="2.6e-7" iyz="0" izz="3.2e-7"/>
    </inertial>
  </link>
  <joint name="rh_RFJ4" type="revolute">
    <parent link="rh_palm"/>
    <child link="rh_rfknuckle"/>
    <origin xyz="-0.011 0 0.095" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.3490658503988659" upper="0.3490658503988659" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- RF proximal phalanx: 45 mm, J3 to J2. -->
  <link name="rh_rfproximal">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.030"/>
      <inertia ixx="9.8e-6" ixy="0" ixz="0" iyy="1.0e-5" iyz="0" izz="1.8e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.045"/></geometry>
      <material name="shadow_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.045"/></geometry>
    </collision>
  </link>
  <joint name="rh_RFJ3" type="revolute">
    <parent link="rh_rfknuckle"/>
    <child link="rh_rfproximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.2617993877991494" upper="1.5707963267948966" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- RF middle phalanx: 25 mm, J2 to J1. -->
  <link name="rh_rfmiddle">
    <inertial>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <mass value="0.017"/>
      <inertia ixx="2.6e-6" ixy="0" ixz="0" iyy="2.7e-6" iyz="0" izz="8.7e-7"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.025"/></geometry>
      <material name="shadow_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.025"/></geometry>
    </collision>
  </link>
  <joint name="rh_RFJ2" type="revolute">
    <parent link="rh_rfproximal"/>
    <child link="rh_rfmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5707963267948966" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- RF distal phalanx: 26 mm, J1 to the tip. -->
  <link name="rh_rfdistal">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="9.4e-7" ixy="0" ixz="0" iyy="1.1e-6" iyz="0" izz="5.3e-7"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.013" rpy="0 0 0"/>
      <geometry><cylinder radius="0.008" length="0.026"/></geometry>
      <material name="shadow_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.013" rpy="0 0 0"/>
      <geometry><cylinder radius="0.008" length="0.026"/></geometry>
    </collision>
  </link>
  <joint name="rh_RFJ1" type="revolute">
    <parent link="rh_rfmiddle"/>
    <child link="rh_rfdistal"/>
    <origin xyz="0 0 0.025" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5707963267948966" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- RF fingertip frame, 26 mm beyond J1 (no inertial origin on purpose). -->
  <link name="rh_rftip">
    <inertial>
      <mass value="0.001"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="rh_RFtip" type="fixed">
    <parent link="rh_rfdistal"/>
    <child link="rh_rftip"/>
    <origin xyz="0 0 0.026" rpy="0 0 0"/>
  </joint>

  <!-- ===== LF ===== -->
  <!-- LF metacarpal: LFJ5 (palm cupping) to LFJ4; its collision box is aligned with the palm at q = 0 and spans LFJ5 to LFJ4. -->
  <link name="rh_lfmetacarpal">
    <inertial>
      <origin xyz="0.03174867647058824 0 0.02235294117647059" rpy="0 0 0"/>
      <mass value="0.030"/>
      <inertia ixx="1.45e-5" ixy="0" ixz="0" iyy="1.638e-5" iyz="0" izz="4.272e-6"/>
    </inertial>
    <visual>
      <origin xyz="0.026986375 0 0.018897315" rpy="0 0.9599 0"/>
      <geometry><box size="0.022 0.022 0.066"/></geometry>
      <material name="shadow_grey"/>
    </visual>
    <collision>
      <origin xyz="0.026986375 0 0.018897315" rpy="0 0.9599 0"/>
      <geometry><box size="0.022 0.022 0.066"/></geometry>
    </collision>
  </link>
  <joint name="rh_LFJ5" type="revolute">
    <parent link="rh_palm"/>
    <child link="rh_lfmetacarpal"/>
    <origin xyz="-0.033 0 0.02071" rpy="0 -0.9599 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.7853981633974483" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- LF knuckle: J4 (abduction) and J3 (flexion) share this point. -->
  <link name="rh_lfknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="2.6e-7" ixy="0" ixz="0" iyy="2.6e-7" iyz="0" izz="3.2e-7"/>
    </inertial>
  </link>
  <joint name="rh_LFJ4" type="revolute">
    <parent link="rh_lfmetacarpal"/>
    <child link="rh_lfknuckle"/>
    <origin xyz="0.05397275 0 0.03779463" rpy="0 0.9599 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.3490658503988659" upper="0.3490658503988659" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- LF proximal phalanx: 45 mm, J3 to J2. -->
  <link name="rh_lfproximal">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.030"/>
      <inertia ixx="9.8e-6" ixy="0" ixz="0" iyy="1.0e-5" iyz="0" izz="1.8e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.045"/></geometry>
      <material name="shadow_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.045"/></geometry>
    </collision>
  </link>
  <joint name="rh_LFJ3" type="revolute">
    <parent link="rh_lfknuckle"/>
    <child link="rh_lfproximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.2617993877991494" upper="1.5707963267948966" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- LF middle phalanx: 25 mm, J2 to J1. -->
  <link name="rh_lfmiddle">
    <inertial>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <mass value="0.017"/>
      <inertia ixx="2.6e-6" ixy="0" ixz="0" iyy="2.7e-6" iyz="0" izz="8.7e-7"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.025"/></geometry>
      <material name="shadow_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.025"/></geometry>
    </collision>
  </link>
  <joint name="rh_LFJ2" type="revolute">
    <parent link="rh_lfproximal"/>
    <child link="rh_lfmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5707963267948966" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- LF distal phalanx: 26 mm, J1 to the tip. -->
  <link name="rh_lfdistal">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="9.4e-7" ixy="0" ixz="0" iyy="1.1e-6" iyz="0" izz="5.3e-7"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.013" rpy="0 0 0"/>
      <geometry><cylinder radius="0.008" length="0.026"/></geometry>
      <material name="shadow_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.013" rpy="0 0 0"/>
      <geometry><cylinder radius="0.008" length="0.026"/></geometry>
    </collision>
  </link>
  <joint name="rh_LFJ1" type="revolute">
    <parent link="rh_lfmiddle"/>
    <child link="rh_lfdistal"/>
    <origin xyz="0 0 0.025" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5707963267948966" effort="2" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- LF fingertip frame, 26 mm beyond J1 (no inertial origin on purpose). -->
  <link name="rh_lftip">
    <inertial>
      <mass value="0.001"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="rh_LFtip" type="fixed">
    <parent link="rh_lfdistal"/>
    <child link="rh_lftip"/>
    <origin xyz="0 0 0.026" rpy="0 0 0"/>
  </joint>

  <!-- ===== TH ===== -->
  <!-- Thumb base: THJ5 (rotation) and THJ4 (abduction) share this point. -->
  <link name="rh_thbase">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.010"/>
      <inertia ixx="1.6e-7" ixy="0" ixz="0" iyy="1.6e-7" iyz="0" izz="1.6e-7"/>
    </inertial>
  </link>
  <joint name="rh_THJ5" type="revolute">
    <parent link="rh_palm"/>
    <child link="rh_thbase"/>
    <origin xyz="0.034 -0.00858 0.029" rpy="-0.7853981633974483 0 -1.5707963267948966"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.0471975511965976" upper="1.0471975511965976" effort="5.0" velocity="4.0"/>
    <dynamics damping="0.2"/>
  </joint>

  <!-- Thumb proximal phalanx: 38 mm, THJ4 to THJ3. -->
  <link name="rh_thproximal">
    <inertial>
      <origin xyz="0 0 0.019" rpy="0 0 0"/>
      <mass value="0.040"/>
      <inertia ixx="1.36e-5" ixy="0" ixz="0" iyy="1.36e-5" iyz="0" izz="3.13e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.019" rpy="0 0 0"/>
      <geometry><cylinder radius="0.010" length="0.038"/></geometry>
      <material name="shadow_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.019" rpy="0 0 0"/>
      <geometry><cylinder radius="0.010" length="0.038"/></geometry>
    </collision>
  </link>
  <joint name="rh_THJ4" type="revolute">
    <parent link="rh_thbase"/>
    <child link="rh_thproximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.2217304763960306" effort="3" velocity="4.0"/>
    <dynamics damping="0.2"/>
  </joint>

  <!-- Thumb hub: THJ3 and THJ2 share this point. -->
  <link name="rh_thhub">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.005"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="3e-7"/>
    </inertial>
  </link>
  <joint name="rh_THJ3" type="revolute">
    <parent link="rh_thproximal"/>
    <child link="rh_thhub"/>
    <origin xyz="0 0 0.038" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.20943951023931953" upper="0.20943951023931953" effort="2.0" velocity="4.0"/>
    <dynamics damping="0.2"/>
  </joint>

  <!-- Thumb middle phalanx: 32 mm, THJ2 to THJ1. -->
  <link name="rh_thmiddle">
    <inertial>
      <origin xyz="0 0 0.016" rpy="0 0 0"/>
      <mass value="0.020"/>
      <inertia ixx="5.1e-6" ixy="0" ixz="0" iyy="5.1e-6" iyz="0" izz="1.21e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.016" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.032"/></geometry>
      <material name="shadow_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.016" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0095" length="0.032"/></geometry>
    </collision>
  </link>
  <joint name="rh_THJ2" type="revolute">
    <parent link="rh_thhub"/>
    <child link="rh_thmiddle"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6981317007977318" upper="0.6981317007977318" effort="2.0" velocity="2.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <!-- Thumb distal phalanx: 27.5 mm, THJ1 to the tip. -->
  <link name="rh_thdistal">
    <inertial>
      <origin xyz="0 0 0.01375" rpy="0 0 0"/>
      <mass value="0.016"/>
      <inertia ixx="2.1e-6" ixy="0" ixz="0" iyy="2.2e-6" iyz="0" izz="1.0e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.01375" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.0275"/></geometry>
      <material name="shadow_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.01375" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.0275"/></geometry>
    </collision>
  </link>
  <joint name="rh_THJ1" type="revolute">
    <parent link="rh_thmiddle"/>
    <child link="rh_thdistal"/>
    <origin xyz="0 0 0.032" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.2617993877991494" upper="1.5707963267948966" effort="1.0" velocity="4.0"/>
    <dynamics damping="0.2"/>
  </joint>

  <!-- Thumb tip frame, 27.5 mm beyond THJ1 (no inertial origin on purpose). -->
  <link name="rh_thtip">
    <inertial>
      <mass value="0.001"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="rh_thtip" type="fixed">
    <parent link="rh_thdistal"/>
    <child link="rh_thtip"/>
    <origin xyz="0 0 0.0275" rpy="0 0 0"/>
  </joint>

</robot>
