<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4" main_tree_to_execute="MainTree">
  <BehaviorTree ID="MainTree">
    <ReactiveSequence name="Goal">
      <ReactiveFallback>
        <isHolding o="can" r="fetch"/>
        <Fallback>
          <ReactiveSequence>
            <ReactiveFallback>
              <Sequence name="PostConditionTree">
                <canReachObj o="can" r="fetch"/>
                <objectAtPose o="can" p="near"/>
              </Sequence>
              <ReactiveSequence>
                <Sequence>
                  <ReactiveFallback>
                    <Sequence name="PostConditionTree">
                      <canReachObj o="can" r="fetch"/>
                      <hasFlatEnd name="hasFlatEnd*1" r="fetch"/>
                      <canReachPose name="canReachPose*2" p="near" r="fetch"/>
                    </Sequence>
                    <ReactiveSequence>
                      <robotHandEmpty r="fetch"/>
                      <canReachObj o="stick" r="fetch"/>
                      <augment r="fetch" t="stick"/>
                    </ReactiveSequence>
                  </ReactiveFallback>
                  <Fallback>
                    <Sequence name="PostConditionTree">
                      <canReachObj o="can" r="fetch"/>
                      <hasFlatEnd name="hasFlatEnd*1" r="fetch"/>
                      <canReachPose name="canReachPose*2" p="near" r="fetch"/>
                    </Sequence>
                    <push name="push*3" o="can" p="near" r="fetch"/>
                  </Fallback>
                </Sequence>
                <hasFlatEnd name="hasFlatEnd*1" r="fetch"/>
                <isSlidable o="can"/>
                <straightLineExists o="can" p="near"/>
                <canReachPose name="canReachPose*2" p="near" r="fetch"/>
                <push name="push*3" o="can" p="near" r="fetch"/>
              </ReactiveSequence>
            </ReactiveFallback>
            <ReactiveFallback>
              <robotHandEmpty r="fetch"/>
              <ReactiveSequence>
                <isHolding o="stick" r="fetch"/>
                <drop o="stick" r="fetch"/>
              </ReactiveSequence>
            </ReactiveFallback>
            <isObjectFree o="can"/>
            <pick-up o="can" r="fetch"/>
          </ReactiveSequence>
          <ReactiveSequence>
            <ReactiveFallback>
              <Sequence name="PostConditionTree">
                <canReachObj o="can" r="fetch"/>
                <objectAtPose o="can" p="near"/>
              </Sequence>
              <ReactiveSequence>
                <Sequence>
                  <ReactiveFallback>
                    <Sequence name="PostConditionTree">
                      <canReachObj o="can" r="fetch"/>
                      <hasFlatEnd name="hasFlatEnd*4" r="fetch"/>
                      <canReachPose name="canReachPose*5" p="near" r="fetch"/>
                    </Sequence>
                    <ReactiveSequence>
                      <robotHandEmpty r="fetch"/>
                      <canReachObj o="stick" r="fetch"/>
                      <augment r="fetch" t="stick"/>
                    </ReactiveSequence>
                  </ReactiveFallback>
                  <Fallback>
                    <Sequence name="PostConditionTree">
                      <canReachObj o="can" r="fetch"/>
                      <hasFlatEnd name="hasFlatEnd*4" r="fetch"/>
                      <canReachPose name="canReachPose*5" p="near" r="fetch"/>
                    </Sequence>
                    <push name="push*6" o="can" p="near" r="fetch"/>
                  </Fallback>
                </Sequence>
                <hasFlatEnd name="hasFlatEnd*4" r="fetch"/>
                <isSlidable o="can"/>
                <straightLineExists o="can" p="near"/>
                <canReachPose name="canReachPose*5" p="near" r="fetch"/>
                <push name="push*6" o="can" p="near" r="fetch"/>
              </ReactiveSequence>
            </ReactiveFallback>
            <ReactiveFallback>
              <robotHandEmpty r="fetch"/>
              <ReactiveSequence>
                <isHolding o="stick" r="fetch"/>
                <drop o="stick" r="fetch"/>
              </ReactiveSequence>
            </ReactiveFallback>
            <augment r="fetch" t="can"/>
          </ReactiveSequence>
        </Fallback>
      </ReactiveFallback>
    </ReactiveSequence>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="augment">
      <input_port name="r"/>
      <input_port name="t"/>
    </Action>
    <Action ID="drop">
      <input_port name="o"/>
      <input_port name="r"/>
    </Action>
    <Action ID="pick-up">
      <input_port name="o"/>
      <input_port name="r"/>
    </Action>
    <Action ID="push">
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
    <Condition ID="hasFlatEnd">
      <input_port name="r"/>
    </Condition>
    <Condition ID="isHolding">
      <input_port name="o"/>
      <input_port name="r"/>
    </Condition>
    <Condition ID="isObjectFree">
      <input_port name="o"/>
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
