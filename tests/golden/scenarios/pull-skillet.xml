<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4" main_tree_to_execute="MainTree">
  <BehaviorTree ID="MainTree">
    <ReactiveSequence name="Goal">
      <ReactiveFallback>
        <objectAtPose o="can" p="near" p_pose="0.720;0.000;0.811;0.000;0.000;0.000;1.000"/>
        <ReactiveSequence>
          <canReachObj name="canReachObj*1" o="can" r="fetch"/>
          <Sequence>
            <ReactiveFallback>
              <Sequence name="PostConditionTree">
                <hasHook r="fetch"/>
                <canReachObj name="canReachObj*1" o="can" r="fetch"/>
                <canReachPose name="canReachPose*2" p="near" r="fetch" p_pose="0.720;0.000;0.811;0.000;0.000;0.000;1.000"/>
              </Sequence>
              <Fallback>
                <ReactiveSequence>
                  <robotHandEmpty r="fetch"/>
                  <canReachObj o="skillet" r="fetch"/>
                  <augment r="fetch" t="skillet" frame="world" pre_grasp="0.461;-0.270;0.893;0.000;0.707;0.000;0.707" grasp="0.461;-0.270;0.793;0.000;0.707;0.000;0.707" approach="above" tool_in_gripper="0.020;0.000;0.289;0.707;0.000;-0.707;0.000" contact_in_gripper="0.039;0.070;0.180;0.707;0.000;-0.707;0.000"/>
                </ReactiveSequence>
                <ReactiveSequence>
                  <robotHandEmpty r="fetch"/>
                  <canReachObj o="umbrella" r="fetch"/>
                  <augment r="fetch" t="umbrella" frame="world" pre_grasp="0.650;0.300;0.885;-0.707;0.000;0.707;0.000" grasp="0.650;0.300;0.785;-0.707;0.000;0.707;0.000" approach="above" tool_in_gripper="0.005;0.000;-0.600;0.000;-0.707;0.000;0.707" contact_in_gripper="0.005;0.081;0.180;-0.707;0.000;0.707;0.000"/>
                </ReactiveSequence>
              </Fallback>
            </ReactiveFallback>
            <Fallback>
              <Sequence name="PostConditionTree">
                <hasHook r="fetch"/>
                <canReachObj name="canReachObj*1" o="can" r="fetch"/>
                <canReachPose name="canReachPose*2" p="near" r="fetch" p_pose="0.720;0.000;0.811;0.000;0.000;0.000;1.000"/>
              </Sequence>
              <pull name="pull*3" o="can" p="near" r="fetch" p_pose="0.720;0.000;0.811;0.000;0.000;0.000;1.000" frame="world" contact_in_gripper="0.039;0.070;0.180;0.707;0.000;-0.707;0.000" engage="0.788;-0.070;0.862;0.000;0.707;0.000;0.707" contact="0.968;0.000;0.823;0.000;0.000;1.000;0.000" stroke="0.788;-0.070;0.862;0.000;0.707;0.000;0.707|0.573;-0.070;0.862;0.000;0.707;0.000;0.707" retreat="0.573;-0.070;0.942;0.000;0.707;0.000;0.707" target="0.720;0.000;0.811;0.000;0.000;0.000;1.000"/>
            </Fallback>
          </Sequence>
          <isSlidable o="can"/>
          <straightLineExists o="can" p="near" p_pose="0.720;0.000;0.811;0.000;0.000;0.000;1.000"/>
          <canReachPose name="canReachPose*2" p="near" r="fetch" p_pose="0.720;0.000;0.811;0.000;0.000;0.000;1.000"/>
          <pull name="pull*3" o="can" p="near" r="fetch" p_pose="0.720;0.000;0.811;0.000;0.000;0.000;1.000" frame="world" contact_in_gripper="0.039;0.070;0.180;0.707;0.000;-0.707;0.000" engage="0.788;-0.070;0.862;0.000;0.707;0.000;0.707" contact="0.968;0.000;0.823;0.000;0.000;1.000;0.000" stroke="0.788;-0.070;0.862;0.000;0.707;0.000;0.707|0.573;-0.070;0.862;0.000;0.707;0.000;0.707" retreat="0.573;-0.070;0.942;0.000;0.707;0.000;0.707" target="0.720;0.000;0.811;0.000;0.000;0.000;1.000"/>
        </ReactiveSequence>
      </ReactiveFallback>
    </ReactiveSequence>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="augment">
      <input_port name="approach" type="std::string">how the hand comes to the grasp: above (down along -z), axial (along the tool's axis) or lateral (from the side)</input_port>
      <input_port name="contact_in_gripper" type="affpddl::Pose">the tool's contact frame for the action that follows, in gripper_link</input_port>
      <input_port name="frame" type="std::string">the frame every pose of this leaf is in (`world`: the scene's frame, z up)</input_port>
      <input_port name="grasp" type="affpddl::Pose">gripper_link when the hand closes on the tool (move there in a straight line from pre_grasp, then close)</input_port>
      <input_port name="pre_grasp" type="affpddl::Pose">gripper_link at the approach start, 0.10 m before the grasp</input_port>
      <input_port name="r" type="std::string">?r - robot: an object's name</input_port>
      <input_port name="t" type="std::string">?t - physobj: an object's name</input_port>
      <input_port name="tool_in_gripper" type="affpddl::Pose">the tool's frame in gripper_link once held</input_port>
    </Action>
    <Action ID="pull">
      <input_port name="contact" type="affpddl::Pose">the contact frame at the engage pose, in `frame`: the contact point and, along x, the direction of the stroke</input_port>
      <input_port name="contact_in_gripper" type="affpddl::Pose">the held tool's (or the fingertips') contact frame in gripper_link; x: the direction the contact pushes</input_port>
      <input_port name="engage" type="affpddl::Pose">gripper_link at the engage pose: the contact 0.015 m off the body, on the side the motion comes from</input_port>
      <input_port name="frame" type="std::string">the frame every pose of this leaf is in (`world`: the scene's frame, z up)</input_port>
      <input_port name="o" type="std::string">?o - physobj: an object's name</input_port>
      <input_port name="p" type="std::string">?p - pose: an object's name</input_port>
      <input_port name="p_pose" type="affpddl::Pose">the pose p names, in `world`: a region's centre or a pose the planner sampled</input_port>
      <input_port name="r" type="std::string">?r - robot: an object's name</input_port>
      <input_port name="retreat" type="affpddl::Pose">gripper_link after the stroke, the hook lifted off the body by 0.08 m</input_port>
      <input_port name="stroke" type="affpddl::PoseList">gripper_link waypoints of the stroke, from the engage pose to its end, in straight lines, in order; it closes the 0.015 m engage gap, so the body ends at the target</input_port>
      <input_port name="target" type="affpddl::Pose">the pose at which the body must end (its position; orientation as it stands)</input_port>
    </Action>
    <Condition ID="canReachObj">
      <input_port name="o" type="std::string">?o - physobj: an object's name</input_port>
      <input_port name="r" type="std::string">?r - robot: an object's name</input_port>
    </Condition>
    <Condition ID="canReachPose">
      <input_port name="p" type="std::string">?p - pose: an object's name</input_port>
      <input_port name="p_pose" type="affpddl::Pose">the pose p names, in `world`: a region's centre or a pose the planner sampled</input_port>
      <input_port name="r" type="std::string">?r - robot: an object's name</input_port>
    </Condition>
    <Condition ID="hasHook">
      <input_port name="r" type="std::string">?r - robot: an object's name</input_port>
    </Condition>
    <Condition ID="isSlidable">
      <input_port name="o" type="std::string">?o - physobj: an object's name</input_port>
    </Condition>
    <Condition ID="objectAtPose">
      <input_port name="o" type="std::string">?o - physobj: an object's name</input_port>
      <input_port name="p" type="std::string">?p - pose: an object's name</input_port>
      <input_port name="p_pose" type="affpddl::Pose">the pose p names, in `world`: a region's centre or a pose the planner sampled</input_port>
    </Condition>
    <Condition ID="robotHandEmpty">
      <input_port name="r" type="std::string">?r - robot: an object's name</input_port>
    </Condition>
    <Condition ID="straightLineExists">
      <input_port name="o" type="std::string">?o - physobj: an object's name</input_port>
      <input_port name="p" type="std::string">?p - pose: an object's name</input_port>
      <input_port name="p_pose" type="affpddl::Pose">the pose p names, in `world`: a region's centre or a pose the planner sampled</input_port>
    </Condition>
  </TreeNodesModel>
</root>
