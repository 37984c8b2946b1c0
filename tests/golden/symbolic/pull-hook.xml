<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4" main_tree_to_execute="MainTree">
  <BehaviorTree ID="MainTree">
    <ReactiveSequence name="Goal">
      <ReactiveFallback>
        <objectAtPose o="can" p="near"/>
        <ReactiveSequence>
          <Sequence>
            <ReactiveFallback>
              <Sequence name="PostConditionTree">
                <canReachObj o="can" r="fetch"/>
                <hasHook name="hasHook*1" r="fetch"/>
                <canReachPose name="canReachPose*2" p="near" r="fetch"/>
              </Sequence>
              <ReactiveSequence>
                <robotHandEmpty r="fetch"/>
                <canReachObj o="skillet" r="fetch"/>
                <augment r="fetch" t="skillet"/>
              </ReactiveSequence>
            </ReactiveFallback>
            <Fallback>
              <Sequence name="PostConditionTree">
                <canReachObj o="can" r="fetch"/>
                <hasHook name="hasHook*1" r="fetch"/>
                <canReachPose name="canReachPose*2" p="near" r="fetch"/>
              </Sequence>
              <pull name="pull*3" o="can" p="near" r="fetch"/>
            </Fallback>
          </Sequence>
          <hasHook name="hasHook*1" r="fetch"/>
          <isSlidable o="can"/>
          <straightLineExists o="can" p="near"/>
          <canReachPose name="canReachPose*2" p="near" r="fetch"/>
          <pull name="pull*3" o="can" p="near" r="fetch"/>
        </ReactiveSequence>
      </ReactiveFallback>
    </ReactiveSequence>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="augment">
      <input_port name="r"/>
      <input_port name="t"/>
    </Action>
    <Action ID="pull">
      <input_port name="o"/>
      <input_port name="p"/>
      <input_port name="r"/>
    </Action>
    <Condition ID="canReachObj">
      <input_port name="o"/>
      <input_port name="r"/>
    </Condition>
    <Condition ID="canReachPose">
      <input_port name="p"/>
      <input_port name="r"/>
    </Condition>
    <Condition ID="hasHook">
      <input_port name="r"/>
    </Condition>
    <Condition ID="isSlidable">
      <input_port name="o"/>
    </Condition>
    <Condition ID="objectAtPose">
      <input_port name="o"/>
      <input_port name="p"/>
    </Condition>
    <Condition ID="robotHandEmpty">
      <input_port name="r"/>
    </Condition>
    <Condition ID="straightLineExists">
      <input_port name="o"/>
      <input_port name="p"/>
    </Condition>
  </TreeNodesModel>
</root>
