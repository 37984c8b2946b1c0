<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4" main_tree_to_execute="MainTree">
  <BehaviorTree ID="MainTree">
    <ReactiveSequence name="Goal">
      <ReactiveFallback>
        <objectAtPose o="can" p="beyond"/>
        <Fallback>
          <ReactiveSequence>
            <Sequence>
              <ReactiveFallback>
                <Sequence name="PostConditionTree">
                  <canReachObj o="can" r="fetch"/>
                  <hasFlatEnd name="hasFlatEnd*1" r="fetch"/>
                  <canReachPose name="canReachPose*2" p="beyond" r="fetch"/>
                </Sequence>
                <ReactiveSequence>
                  <robotHandEmpty r="fetch"/>
                  <canReachObj o="hammer" r="fetch"/>
                  <augment r="fetch" t="hammer"/>
                </ReactiveSequence>
              </ReactiveFallback>
              <Fallback>
                <Sequence name="PostConditionTree">
                  <canReachObj o="can" r="fetch"/>
                  <hasFlatEnd name="hasFlatEnd*1" r="fetch"/>
                  <canReachPose name="canReachPose*2" p="beyond" r="fetch"/>
                </Sequence>
                <push name="push*3" o="can" p="beyond" r="fetch"/>
              </Fallback>
            </Sequence>
            <hasFlatEnd name="hasFlatEnd*1" r="fetch"/>
            <isSlidable o="can"/>
            <ReactiveFallback>
              <Sequence name="PostConditionTree">
                <straightLineExists o="can" p="beyond"/>
                <objectAtPose o="can" p="mid2"/>
              </Sequence>
              <ReactiveSequence>
                <canReachObj name="canReachObj*4" o="can" r="fetch"/>
                <hasFlatEnd r="fetch"/>
                <isSlidable o="can"/>
                <ReactiveFallback>
                  <Sequence name="PostConditionTree">
                    <straightLineExists o="can" p="mid2"/>
                    <canReachObj name="canReachObj*4" o="can" r="fetch"/>
                    <objectAtPose o="can" p="mid3"/>
                  </Sequence>
                  <Fallback>
                    <ReactiveSequence>
                      <canReachObj o="can" r="fetch"/>
                      <hasFlatEnd r="fetch"/>
                      <isSlidable o="can"/>
                      <straightLineExists o="can" p="mid3"/>
                      <canReachPose p="mid3" r="fetch"/>
                      <push o="can" p="mid3" r="fetch"/>
                    </ReactiveSequence>
                    <ReactiveSequence>
                      <canReachObj o="can" r="fetch"/>
                      <hasHook r="fetch"/>
                      <isSlidable o="can"/>
                      <straightLineExists o="can" p="mid3"/>
                      <canReachPose p="mid3" r="fetch"/>
                      <pull o="can" p="mid3" r="fetch"/>
                    </ReactiveSequence>
                  </Fallback>
                </ReactiveFallback>
                <canReachPose p="mid2" r="fetch"/>
                <push o="can" p="mid2" r="fetch"/>
              </ReactiveSequence>
            </ReactiveFallback>
            <canReachPose name="canReachPose*2" p="beyond" r="fetch"/>
            <push name="push*3" o="can" p="beyond" r="fetch"/>
          </ReactiveSequence>
          <ReactiveSequence>
            <Sequence>
              <ReactiveFallback>
                <Sequence name="PostConditionTree">
                  <canReachObj o="can" r="fetch"/>
                  <hasHook name="hasHook*5" r="fetch"/>
                  <canReachPose name="canReachPose*6" p="beyond" r="fetch"/>
                </Sequence>
                <ReactiveSequence>
                  <robotHandEmpty r="fetch"/>
                  <canReachObj o="hammer" r="fetch"/>
                  <augment r="fetch" t="hammer"/>
                </ReactiveSequence>
              </ReactiveFallback>
              <Fallback>
                <Sequence name="PostConditionTree">
                  <canReachObj o="can" r="fetch"/>
                  <hasHook name="hasHook*5" r="fetch"/>
                  <canReachPose name="canReachPose*6" p="beyond" r="fetch"/>
                </Sequence>
                <pull name="pull*7" o="can" p="beyond" r="fetch"/>
              </Fallback>
            </Sequence>
            <hasHook name="hasHook*5" r="fetch"/>
            <isSlidable o="can"/>
            <ReactiveFallback>
              <Sequence name="PostConditionTree">
                <straightLineExists o="can" p="beyond"/>
                <objectAtPose o="can" p="mid2"/>
              </Sequence>
              <ReactiveSequence>
                <canReachObj name="canReachObj*8" o="can" r="fetch"/>
                <hasFlatEnd r="fetch"/>
                <isSlidable o="can"/>
                <ReactiveFallback>
                  <Sequence name="PostConditionTree">
                    <straightLineExists o="can" p="mid2"/>
                    <canReachObj name="canReachObj*8" o="can" r="fetch"/>
                    <objectAtPose o="can" p="mid3"/>
                  </Sequence>
                  <ReactiveSequence>
                    <canReachObj o="can" r="fetch"/>
                    <hasFlatEnd r="fetch"/>
                    <isSlidable o="can"/>
                    <straightLineExists o="can" p="mid3"/>
                    <canReachPose p="mid3" r="fetch"/>
                    <push o="can" p="mid3" r="fetch"/>
                  </ReactiveSequence>
                </ReactiveFallback>
                <canReachPose p="mid2" r="fetch"/>
                <push o="can" p="mid2" r="fetch"/>
              </ReactiveSequence>
            </ReactiveFallback>
            <canReachPose name="canReachPose*6" p="beyond" r="fetch"/>
            <pull name="pull*7" o="can" p="beyond" r="fetch"/>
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
    <Action ID="pull">
      <input_port name="o"/>
      <input_port name="p"/>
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
