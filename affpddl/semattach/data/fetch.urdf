<?xml version="1.0"?>
<!-- affpddl's own description of the Fetch mobile manipulator (base, torso, 7-DOF arm, gripper).
     Kinematics: the published joint origins, axes and limits (docs/../notes geometry.md).
     Collision geometry: simplified primitives (boxes and cylinders), each fitted by a script to the convex
     hull of a slab of the corresponding manufacturer collision mesh plus a 1 mm margin, so that every
     primitive set covers the real link (conservative).  Fingers are fixed closed, as in the reference
     model.  gripper_link is the grasp centre between the finger pads; gripper_tip_link is the fingertip
     (0.031 m further along x).  No visual geometry and no inertia: this file serves kinematics and
     collision checking only. -->
<robot name="fetch">
  <link name="base_link">
    <collision><origin xyz="-0.00568841 0.000143228 0.0149555" rpy="0 0 0"/><geometry><cylinder radius="0.272947" length="0.0319094"/></geometry></collision>  <!-- covers base_link -->
    <collision><origin xyz="-0.000599414 5.1669e-07 0.194412" rpy="0 0 0"/><geometry><cylinder radius="0.288189" length="0.331003"/></geometry></collision>  <!-- covers base_link -->
    <collision><origin xyz="-0.187051 0 0.589793" rpy="0 0 0"/><geometry><box size="0.138223 0.3127 0.463875"/></geometry></collision>  <!-- covers torso_fixed_link -->
    <collision><origin xyz="-0.122525 0.231753 0.307638" rpy="1.5708 0 0"/><geometry><cylinder radius="0.0225148" length="0.0452761"/></geometry></collision>  <!-- covers estop_link -->
    <collision><origin xyz="0.2254 0 0.239527" rpy="0 0 0"/><geometry><box size="0.0773821 0.0397025 0.0287626"/></geometry></collision>  <!-- covers laser_link -->
  </link>
  <link name="torso_lift_link">
    <collision><origin xyz="-0.0508937 4.39584e-07 0.0524376" rpy="0 0 0"/><geometry><box size="0.269718 0.343677 0.0498754"/></geometry></collision>  <!-- covers torso_lift_link -->
    <collision><origin xyz="-0.0571726 2.3952e-07 0.100313" rpy="0 0 0"/><geometry><cylinder radius="0.18148" length="0.0498754"/></geometry></collision>  <!-- covers torso_lift_link -->
    <collision><origin xyz="-0.0348068 -2.75531e-08 0.148188" rpy="0 0 0"/><geometry><cylinder radius="0.192028" length="0.0498754"/></geometry></collision>  <!-- covers torso_lift_link -->
    <collision><origin xyz="-0.0248933 6.19044e-07 0.267877" rpy="0 0 0"/><geometry><cylinder radius="0.19749" length="0.193501"/></geometry></collision>  <!-- covers torso_lift_link -->
    <collision><origin xyz="-0.0303244 1.23199e-06 0.411503" rpy="0 0 0"/><geometry><cylinder radius="0.194396" length="0.0977507"/></geometry></collision>  <!-- covers torso_lift_link -->
    <collision><origin xyz="-0.0383996 -1.28106e-06 0.507254" rpy="0 0 0"/><geometry><cylinder radius="0.190022" length="0.0977507"/></geometry></collision>  <!-- covers torso_lift_link -->
    <collision><origin xyz="-0.0363482 0.000508864 0.579067" rpy="0 0 0"/><geometry><cylinder radius="0.17575" length="0.0498754"/></geometry></collision>  <!-- covers torso_lift_link -->
    <collision><origin xyz="0.00496941 0 -0.134904" rpy="0 0 0"/><geometry><box size="0.0783555 0.3008 0.328808"/></geometry></collision>  <!-- covers bellows_link -->
  </link>
  <link name="shoulder_pan_link">
    <collision><origin xyz="-0.0424379 -1.82578e-05 0.00568232" rpy="0 0 0"/><geometry><box size="0.0211242 0.082535 0.109365"/></geometry></collision>  <!-- covers shoulder_pan_link -->
    <collision><origin xyz="-0.0233136 9.9294e-06 0.0152154" rpy="0 0 0"/><geometry><box size="0.0211242 0.102203 0.128431"/></geometry></collision>  <!-- covers shoulder_pan_link -->
    <collision><origin xyz="0.00537274 -0.0050348 0.0306062" rpy="0 0 0"/><geometry><box size="0.0402485 0.11607 0.159212"/></geometry></collision>  <!-- covers shoulder_pan_link -->
    <collision><origin xyz="0.0436212 -0.0136251 0.0358381" rpy="0 0 0"/><geometry><box size="0.0402485 0.122845 0.169676"/></geometry></collision>  <!-- covers shoulder_pan_link -->
    <collision><origin xyz="0.0818697 -0.0198176 0.0393591" rpy="0 0 0"/><geometry><box size="0.0402485 0.111365 0.164096"/></geometry></collision>  <!-- covers shoulder_pan_link -->
    <collision><origin xyz="0.120118 -0.0257839 0.0505618" rpy="0 0 0"/><geometry><box size="0.0402485 0.0994322 0.141863"/></geometry></collision>  <!-- covers shoulder_pan_link -->
    <collision><origin xyz="0.148805 -0.0317502 0.0595938" rpy="0 0 0"/><geometry><box size="0.0211242 0.0874995 0.115288"/></geometry></collision>  <!-- covers shoulder_pan_link -->
    <collision><origin xyz="0.167929 -0.0347334 0.0599981" rpy="0 0 0"/><geometry><box size="0.0211242 0.0815332 0.0898311"/></geometry></collision>  <!-- covers shoulder_pan_link -->
  </link>
  <link name="shoulder_lift_link">
    <collision><origin xyz="-0.0503333 0.0320149 0" rpy="0 0 0"/><geometry><box size="0.0213333 0.0789701 0.0900249"/></geometry></collision>  <!-- covers shoulder_lift_link -->
    <collision><origin xyz="-0.0116667 0.0235919 0" rpy="0 0 0"/><geometry><box size="0.06 0.0958161 0.121343"/></geometry></collision>  <!-- covers shoulder_lift_link -->
    <collision><origin xyz="0.0366667 0.0179766 0" rpy="0 0 0"/><geometry><box size="0.0406667 0.107047 0.120303"/></geometry></collision>  <!-- covers shoulder_lift_link -->
    <collision><origin xyz="0.0753333 0.0184203 -1.21755e-07" rpy="0 1.5708 0"/><geometry><cylinder radius="0.0653023" length="0.0406667"/></geometry></collision>  <!-- covers shoulder_lift_link -->
    <collision><origin xyz="0.114 0.0096931 -5.16874e-08" rpy="0 1.5708 0"/><geometry><cylinder radius="0.0626934" length="0.0406667"/></geometry></collision>  <!-- covers shoulder_lift_link -->
    <collision><origin xyz="0.152667 0.00467611 6.1678e-08" rpy="0 1.5708 0"/><geometry><cylinder radius="0.0576761" length="0.0406667"/></geometry></collision>  <!-- covers shoulder_lift_link -->
  </link>
  <link name="upperarm_roll_link">
    <collision><origin xyz="-0.018875 -0.00588774 -6.6869e-09" rpy="0 1.5708 0"/><geometry><cylinder radius="0.0588877" length="0.06025"/></geometry></collision>  <!-- covers upperarm_roll_link -->
    <collision><origin xyz="0.0296667 -0.010899 -8.8634e-07" rpy="0 1.5708 0"/><geometry><cylinder radius="0.0619908" length="0.0408333"/></geometry></collision>  <!-- covers upperarm_roll_link -->
    <collision><origin xyz="0.0782083 -0.0155022 0" rpy="0 0 0"/><geometry><box size="0.06025 0.111996 0.106"/></geometry></collision>  <!-- covers upperarm_roll_link -->
    <collision><origin xyz="0.136458 -0.0234494 0" rpy="0 0 0"/><geometry><box size="0.06025 0.0961011 0.106"/></geometry></collision>  <!-- covers upperarm_roll_link -->
    <collision><origin xyz="0.175292 -0.0313967 0" rpy="0 0 0"/><geometry><box size="0.0214167 0.0802067 0.0828687"/></geometry></collision>  <!-- covers upperarm_roll_link -->
  </link>
  <link name="elbow_flex_link">
    <collision><origin xyz="-0.0429167 0.0330864 0" rpy="0 0 0"/><geometry><box size="0.0201667 0.0768272 0.0809442"/></geometry></collision>  <!-- covers elbow_flex_link -->
    <collision><origin xyz="-0.00658334 0.023942 0" rpy="0 0 0"/><geometry><box size="0.0565 0.0951159 0.105879"/></geometry></collision>  <!-- covers elbow_flex_link -->
    <collision><origin xyz="0.0479167 0.0147977 0" rpy="0 0 0"/><geometry><box size="0.0565 0.113405 0.105952"/></geometry></collision>  <!-- covers elbow_flex_link -->
    <collision><origin xyz="0.102417 0.00997246 1.41996e-07" rpy="0 1.5708 0"/><geometry><cylinder radius="0.0629725" length="0.0565"/></geometry></collision>  <!-- covers elbow_flex_link -->
    <collision><origin xyz="0.147833 0.00381646 -1.1568e-07" rpy="0 1.5708 0"/><geometry><cylinder radius="0.0568167" length="0.0383333"/></geometry></collision>  <!-- covers elbow_flex_link -->
  </link>
  <link name="forearm_roll_link">
    <collision><origin xyz="-0.014625 -0.00723117 3.55754e-07" rpy="0 1.5708 0"/><geometry><cylinder radius="0.0602313" length="0.03675"/></geometry></collision>  <!-- covers forearm_roll_link -->
    <collision><origin xyz="0.020125 -0.0118312 0" rpy="0 0 0"/><geometry><box size="0.03675 0.129239 0.106"/></geometry></collision>  <!-- covers forearm_roll_link -->
    <collision><origin xyz="0.054875 -0.0292964 1.37388e-07" rpy="0 1.5708 0"/><geometry><cylinder radius="0.0629322" length="0.03675"/></geometry></collision>  <!-- covers forearm_roll_link -->
    <collision><origin xyz="0.089625 -0.0380591 0" rpy="0 0 0"/><geometry><box size="0.03675 0.0998818 0.106"/></geometry></collision>  <!-- covers forearm_roll_link -->
    <collision><origin xyz="0.124375 -0.0488705 0" rpy="0 0 0"/><geometry><box size="0.03675 0.078259 0.106"/></geometry></collision>  <!-- covers forearm_roll_link -->
    <collision><origin xyz="0.159125 -0.0596819 0" rpy="0 0 0"/><geometry><box size="0.03675 0.0566362 0.0999134"/></geometry></collision>  <!-- covers forearm_roll_link -->
  </link>
  <link name="wrist_flex_link">
    <collision><origin xyz="-0.0449792 0.0065 0" rpy="0 0 0"/><geometry><box size="0.0160417 0.123 0.0729236"/></geometry></collision>  <!-- covers wrist_flex_link -->
    <collision><origin xyz="0.0252292 0.0065 0" rpy="0 0 0"/><geometry><box size="0.128375 0.123 0.106"/></geometry></collision>  <!-- covers wrist_flex_link -->
    <collision><origin xyz="0.102458 0.00127906 5.51887e-05" rpy="0 1.5708 0"/><geometry><cylinder radius="0.0591208" length="0.0300833"/></geometry></collision>  <!-- covers wrist_flex_link -->
  </link>
  <link name="wrist_roll_link">
    <collision><origin xyz="-0.00175 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.053" length="0.0445"/></geometry></collision>  <!-- covers wrist_roll_link -->
  </link>
  <link name="gripper_link">
    <collision><origin xyz="-0.093 0 -0.000129173" rpy="0 0 0"/><geometry><box size="0.12395 0.128075 0.0814583"/></geometry></collision>  <!-- covers gripper_link -->
    <collision><origin xyz="0.001 0.00685 0" rpy="0 0 0"/><geometry><box size="0.062 0.0163 0.0283"/></geometry></collision>  <!-- covers r_gripper_finger_link -->
    <collision><origin xyz="0.001 -0.00685 0" rpy="0 0 0"/><geometry><box size="0.062 0.0163 0.0283"/></geometry></collision>  <!-- covers l_gripper_finger_link -->
  </link>
  <link name="gripper_tip_link"/>
  <joint name="torso_lift_joint" type="prismatic">
    <parent link="base_link"/><child link="torso_lift_link"/><origin xyz="-0.086875 0 0.37743" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.38615" effort="450" velocity="0.1"/>
  </joint>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="torso_lift_link"/><child link="shoulder_pan_link"/><origin xyz="0.119525 0 0.34858" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.6056" upper="1.6056" effort="33.82" velocity="1.256"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_pan_link"/><child link="shoulder_lift_link"/><origin xyz="0.117 0 0.06" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.221" upper="1.518" effort="131.76" velocity="1.454"/>
  </joint>
  <joint name="upperarm_roll_joint" type="continuous">
    <parent link="shoulder_lift_link"/><child link="upperarm_roll_link"/><origin xyz="0.219 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="76.94" velocity="1.571"/>
  </joint>
  <joint name="elbow_flex_joint" type="revolute">
    <parent link="upperarm_roll_link"/><child link="elbow_flex_link"/><origin xyz="0.133 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.251" upper="2.251" effort="66.18" velocity="1.521"/>
  </joint>
  <joint name="forearm_roll_joint" type="continuous">
    <parent link="elbow_flex_link"/><child link="forearm_roll_link"/><origin xyz="0.197 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="29.35" velocity="1.571"/>
  </joint>
  <joint name="wrist_flex_joint" type="revolute">
    <parent link="forearm_roll_link"/><child link="wrist_flex_link"/><origin xyz="0.1245 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.16" upper="2.16" effort="25.7" velocity="2.268"/>
  </joint>
  <joint name="wrist_roll_joint" type="continuous">
    <parent link="wrist_flex_link"/><child link="wrist_roll_link"/><origin xyz="0.1385 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="7.36" velocity="2.268"/>
  </joint>
  <joint name="gripper_axis" type="fixed">
    <parent link="wrist_roll_link"/><child link="gripper_link"/><origin xyz="0.16645 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="gripper_tip_joint" type="fixed">
    <parent link="gripper_link"/><child link="gripper_tip_link"/><origin xyz="0.031 0 0" rpy="0 0 0"/>
  </joint>
</robot>
