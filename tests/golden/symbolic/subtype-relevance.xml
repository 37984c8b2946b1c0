<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4" main_tree_to_execute="MainTree">
  <BehaviorTree ID="MainTree">
    <ReactiveSequence name="Goal">
      <ReactiveFallback>
        <hooked x="wire"/>
        <ReactiveSequence>
          <ReactiveFallback>
            <warm x="wire"/>
            <heat x="wire"/>
          </ReactiveFallback>
          <reshape x="wire"/>
        </ReactiveSequence>
      </ReactiveFallback>
    </ReactiveSequence>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="heat">
      <input_port name="x"/>
    </Action>
    <Action ID="reshape">
      <input_port name="x"/>
    </Action>
    <Condition ID="hooked">
      <input_port name="x"/>
    </Condition>
    <Condition ID="warm">
      <input_port name="x"/>
    </Condition>
  </TreeNodesModel>
</root>
