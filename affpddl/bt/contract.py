"""The node contract: every leaf a planned tree may hold, its ports and what a robot's leaf must do.

One source of truth, read by the XML writer (the TreeNodesModel's typed, described ports), by
`affpddl.planner.ports` (which fills the numeric ports), and by docs/nodes.md (`contract_markdown`, checked
current by tests/test_contract.py).

Which leaves and ports a domain gets is decided from its model, never from names:

* every predicate is a Condition leaf, every action an Action leaf, with the IDs and port names of
  `model.leaf_ids` / `model.port_names`; each PDDL parameter is a port of type ``std::string`` whose value
  is an object's name;
* in a domain whose predicates are bound to the built-in geometric evaluators, what an action does
  physically is read from its RelationTuples and its preconditions' evaluators (`motion_of`): a pose
  ``equality`` is a stroke (a pull when a precondition asks for a hook, else a push), ``affinh`` of the
  end effector a tool grasp, ``boundedness`` made true a pick-up and made false a release.  Each kind has
  its numeric ports (`MOTION_PORTS`), and a parameter the evaluators read as a region (a pose) gets a
  ``<port>_pose`` port with the pose's numbers.

String forms (`POSE`, `POSE_LIST`): a pose is ``x;y;z;qx;qy;qz;qw`` -- a position in metres and a unit
quaternion, seven numbers written with Python's `repr` (they parse back to the same doubles) -- in the
frame that the leaf's ``frame`` port names (``world``: the scene's frame, z up; the robot's base stands
where the scene puts it).  A list of poses joins them with ``|``.  The gripper's poses are those of
``gripper_link``; a contact's frame has x along the direction in which the contact pushes.
"""

from __future__ import annotations

from dataclasses import dataclass

from affpddl.bt import model as bt
from affpddl.model import model as m

NAME = "std::string"
POSE = "affpddl::Pose"
POSE_LIST = "affpddl::PoseList"
FRAME = "world"

STROKE, PUSH, PULL, TOOL, PICK, RELEASE = "stroke", "push", "pull", "tool", "pick", "release"


@dataclass(frozen=True, slots=True)
class Port:
    name: str
    type: str  # the C++ type a leaf reads it as (NAME, POSE, POSE_LIST)
    description: str


@dataclass(frozen=True, slots=True)
class NodeSpec:
    kind: str  # "Action" or "Condition"
    id: str  # the BT.CPP node ID
    pddl: str  # the PDDL predicate or action it stands for, with its parameters
    ports: tuple[Port, ...]
    does: str  # what the leaf must do, and what it returns when


_FRAME_PORT = Port("frame", NAME, f"the frame every pose of this leaf is in (`{FRAME}`: the scene's frame, z up)")

#: The numeric ports of each kind of motion, after the PDDL parameters' ports.
MOTION_PORTS: dict[str, tuple[Port, ...]] = {
    PUSH: (
        _FRAME_PORT,
        Port("contact_in_gripper", POSE, "the held tool's (or the fingertips') contact frame in gripper_link; "
                                         "x: the direction the contact pushes"),
        Port("engage", POSE, "gripper_link at the engage pose: the contact 0.015 m off the body, on the side the "
                             "motion comes from"),
        Port("contact", POSE, "the contact frame at the engage pose, in `frame`: the contact point and, along x, "
                              "the direction of the stroke"),
        Port("stroke", POSE_LIST, "gripper_link waypoints of the stroke, from the engage pose to its end, "
                                  "in straight lines, in order; it closes the 0.015 m engage gap, so the body "
                                  "ends at the target"),
        Port("retreat", POSE, "gripper_link after the stroke, backed off the body by 0.08 m"),
        Port("target", POSE, "the pose at which the body must end (its position; orientation as it stands)"),
    ),
    TOOL: (
        _FRAME_PORT,
        Port("pre_grasp", POSE, "gripper_link at the approach start, 0.10 m before the grasp"),
        Port("grasp", POSE, "gripper_link when the hand closes on the tool (move there in a straight line from "
                            "pre_grasp, then close)"),
        Port("approach", NAME, "how the hand comes to the grasp: above (down along -z), axial (along the "
                               "tool's axis) or lateral (from the side)"),
        Port("tool_in_gripper", POSE, "the tool's frame in gripper_link once held"),
        Port("contact_in_gripper", POSE, "the tool's contact frame for the action that follows, in gripper_link"),
    ),
    PICK: (
        _FRAME_PORT,
        Port("grasp", POSE, "gripper_link when the hand closes on the object"),
    ),
    RELEASE: (
        _FRAME_PORT,
        Port("place", POSE, "gripper_link at which to open the hand: where the object was taken from"),
    ),
}
MOTION_PORTS[PULL] = MOTION_PORTS[PUSH][:5] + (
    Port("retreat", POSE, "gripper_link after the stroke, the hook lifted off the body by 0.08 m"),
    MOTION_PORTS[PUSH][6],
)

_DOES = {
    PUSH: "Move gripper_link to `engage` (collision-free; the body must not be touched on the way), then along "
          "`stroke` so that the contact pushes the body to `target`, then to `retreat`.",
    PULL: "Move gripper_link to `engage` (the hook behind the body, seen from the robot), then along `stroke` so "
          "that the hook pulls the body to `target`, then to `retreat`.",
    TOOL: "Open the hand, move gripper_link to `pre_grasp`, along a straight line to `grasp`, close the hand on "
          "the tool and lift it; from then on the tool is part of the end effector (`tool_in_gripper`).",
    PICK: "Move gripper_link to `grasp`, close the hand on the object and lift it.",
    RELEASE: "Put the held object back at `place`, open the hand, and withdraw.",
}
_RETURNS = ("RUNNING while it moves (it is a StatefulActionNode: onStart sends the motion and returns RUNNING, "
            "onRunning returns RUNNING until it ends), SUCCESS when the motion is done, FAILURE when it cannot be "
            "carried out (no path, a collision, the grasp lost). onHalted stops the motion: the tree halts an "
            "action only when a condition it depends on became false.")
_CONDITION_RETURNS = ("SUCCESS when it holds in the world as observed now, else FAILURE, in the tick that asks "
                      "(a synchronous ConditionNode, never RUNNING).")


def motion_of(domain: m.Domain, action: m.Action) -> str | None:
    """What the action does physically (PUSH, PULL, TOOL, PICK, RELEASE), read from its RelationTuples and the
    evaluators its preconditions bind; None when it is none of these or the domain has no geometric evaluators."""
    if not is_geometric(domain):
        return None
    relations = {(t.disposition.lower(), t.relation.lower(), str(t.params[0]).lower() if t.params else "")
                 for t in action.semantics}
    if any(d == "pose" and r == "equality" for d, r, _ in relations):
        return PULL if "has-hook" in _evaluators_of(domain, action) else PUSH
    if any(r == "affinh" for _, r, _ in relations):
        return TOOL
    if ("boundedness", "equality", "true") in relations:
        return PICK
    if ("boundedness", "equality", "false") in relations:
        return RELEASE
    return None


def is_geometric(domain: m.Domain) -> bool:
    """The domain binds at least one predicate to a built-in (geometric) evaluator."""
    return any(not a.is_python for a in domain.attachments.values())


def _evaluators_of(domain: m.Domain, action: m.Action) -> set[str]:
    return {domain.attachments[a.predicate.lower()].evaluator for a in m.atoms_of(action.precondition)
            if a.predicate.lower() in domain.attachments}


def region_params(domain: m.Domain, params: tuple[m.Parameter, ...], predicates=None) -> list[int]:
    """The indices of `params` that the built-in evaluators read as a region or pose: a parameter whose type
    is the type of a REGION slot of an attached predicate (pose in the tool-use domain)."""
    from affpddl.model.registry import EVALUATORS, REGION

    region_types: set[str] = set()
    for pred in (predicates if predicates is not None else domain.predicates.values()):
        att = domain.attachments.get(pred.name.lower())
        spec = EVALUATORS.get(att.evaluator) if att is not None and not att.is_python else None
        if spec is None or spec.kind != "predicate":
            continue
        for slot, p in zip(spec.slots, pred.params):
            if slot == REGION:
                region_types.update(t.lower() for t in p.types)
    return [i for i, p in enumerate(params) if any(t.lower() in region_types for t in p.types)]


def _param_ports(names: list[str], params: tuple[m.Parameter, ...]) -> list[Port]:
    return [Port(n, NAME, f"{p.name} - {' '.join(p.types) or 'object'}: an object's name")
            for n, p in zip(names, params)]


def _pose_ports(domain: m.Domain, names: list[str], params) -> list[Port]:
    return [Port(f"{names[i]}_pose", POSE, f"the pose {names[i]} names, in `{FRAME}`: a region's centre or a "
                                           "pose the planner sampled")
            for i in region_params(domain, params)]


def node_specs(domain: m.Domain) -> list[NodeSpec]:
    """Every leaf the domain's trees may hold: its conditions (by ID), then its actions (by ID)."""
    from affpddl.model.registry import EVALUATORS

    condition_ids, action_ids = bt.leaf_ids([p.name for p in domain.predicates.values()],
                                            [a.name for a in domain.actions])
    specs: list[NodeSpec] = []
    geometric = is_geometric(domain)
    for pred in sorted(domain.predicates.values(), key=lambda p: condition_ids[p.name]):
        names = bt.port_names([p.name for p in pred.params])
        ports = _param_ports(names, pred.params)
        att = domain.attachments.get(pred.name.lower())
        if att is not None and not att.is_python and att.evaluator in EVALUATORS:
            reads = f"Reads the world through the geometry: {EVALUATORS[att.evaluator].summary}."
            ports += _pose_ports(domain, names, pred.params)
        elif att is not None:
            reads = f"Reads what the domain's attachment `{att.evaluator}` computes."
        else:
            reads = "Reads the symbolic state: whether the fact holds."
        if geometric and att is None:
            ports += _pose_ports(domain, names, pred.params)
        specs.append(NodeSpec("Condition", condition_ids[pred.name], _signature(pred.name, pred.params),
                              tuple(ports), f"{reads} {_CONDITION_RETURNS}"))
    for action in sorted(domain.actions, key=lambda a: action_ids[a.name]):
        names = bt.port_names([p.name for p in action.params])
        ports = _param_ports(names, action.params)
        motion = motion_of(domain, action)
        if geometric:
            ports += _pose_ports(domain, names, action.params)
        if motion is not None:
            ports += MOTION_PORTS[motion]
            does = _DOES[motion]
        else:
            does = "Bring about the action's effects."
        specs.append(NodeSpec("Action", action_ids[action.name], _signature(action.name, action.params),
                              tuple(ports), f"{does} {_RETURNS}"))
    return specs


def _signature(name: str, params) -> str:
    return "(" + " ".join([name] + [f"{p.name} - {p.types[0]}" for p in params]) + ")"


def contract_markdown(domain: m.Domain, title: str) -> str:
    """The contract of a domain's leaves as Markdown (docs/nodes.md)."""
    out = [f"## {title}", ""]
    for spec in node_specs(domain):
        out += [f"### `{spec.id}` ({spec.kind}) — `{spec.pddl}`", "", spec.does, "",
                "| port | type | value |", "| --- | --- | --- |"]
        out += [f"| `{p.name}` | `{p.type}` | {p.description} |" for p in spec.ports]
        out.append("")
    return "\n".join(out)


_INTRO = """# The node contract

What a robot must implement to run the trees `affpddl plan` writes: every node ID, its ports, what the leaf
must do and when it returns RUNNING, SUCCESS or FAILURE. Generated from `affpddl/bt/contract.py`, the source
the XML writer also reads (each `<input_port>` of the TreeNodesModel has the type and description below);
`python -m affpddl.bt.contract > docs/nodes.md` writes this page again, and tests/test_contract.py checks it
is current. examples/btcpp/ registers these leaves against a robot interface in C++.

## The tree around the leaves

The composites are BehaviorTree.CPP 4's own (Sequence, Fallback, their Reactive forms,
RetryUntilSuccessful, Inverter); docs/planner.md says why each is where it is. Two rules for leaves follow
from them:

- a **condition** is synchronous: it answers in the tick that asks, from the world as observed now. It is
  asked at every tick while an action that depends on it runs (a ReactiveSequence re-checks it), so it
  must be cheap, and must not move the robot;
- an **action** is asynchronous (a `StatefulActionNode`): `onStart` sends the motion and returns RUNNING,
  `onRunning` returns RUNNING until the motion ends, then SUCCESS, or FAILURE when it cannot be carried
  out; `onHalted` stops the motion. The planner's trees halt a running action only when a condition it
  depends on became false (tests/test_async_leaves.py ticks every scenario with actions that stay
  RUNNING for several ticks: nothing is ever halted, every action starts once).

A leaf with a symbolic link carries it in its `name` (`push*3`): two leaves with the same link are the
same action or condition (thesis §6).

## Port values

- an object's name (type `std::string`): a PDDL object of the problem, e.g. `o="can"`;
- a pose (type `affpddl::Pose`): `x;y;z;qx;qy;qz;qw`, a position in metres and a unit quaternion
  (qw >= 0), in the frame the leaf's `frame` port names — `world`, the scene's frame, z up. Numbers are
  written so that they parse back to the planner's doubles (Python's `repr`);
- a list of poses (type `affpddl::PoseList`): poses joined by `|`;
- a pose parameter (a region or a sampled pose) keeps its name in its own port (`p="beyond"`,
  `p="pose_1"`) and has its numbers in `<port>_pose`. A sampled pose is named `pose_1`, `pose_2`, ... in
  the order the plan first uses it; `affpddl plan --format plan -o plan.txt` declares them in
  `plan.objects.pddl` (`pose_1 - pose`, its numbers in a comment), `--format json` lists them under
  `geometry.poses`.

Gripper poses are those of the end effector's `gripper_link`; a contact frame has x along the direction
in which the contact pushes. Which numeric ports an action has follows from what it does, read from its
RelationTuples (a pose equality: a stroke, a pull when it needs a hook; affordance inheritance of the end
effector: a tool grasp; boundedness made true: a pick-up, false: a release), never from its name.
Each action leaf carries its own numbers, those of the state the planner predicted before that leaf: the
same action at two places of a tree may have two sets. A leaf the planner found no numbers for leaves its
motion ports out (the TreeNodesModel declares every port of the ID); it must then compute the motion itself
or fail.

A domain without geometric attachments (plain PDDL) has the name ports only: a condition reads whether
its fact holds, an action brings about its effects.
"""


def document(domain: m.Domain) -> str:
    """docs/nodes.md: the rules above, then the contract of `domain`'s leaves."""
    return _INTRO + "\n" + contract_markdown(domain, f"The leaves of the `{domain.name}` domain "
                                                     "(domains/tooluse.pddl)")


if __name__ == "__main__":  # python -m affpddl.bt.contract [DOMAIN] > docs/nodes.md
    import sys
    from pathlib import Path

    from affpddl.frontend import load

    path = sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parents[2] / "domains" / "tooluse.pddl"
    sys.stdout.write(document(load(path).domain))
