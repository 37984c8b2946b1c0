"""The built-in evaluators a domain can bind in its `:attachments` section.

Each evaluator states what it computes and what each argument must be in the
scene: a `body` (a movable object with geometry), the `robot`, or a `region`
(a goal region or pose).  The checker uses these signatures to test a domain's
bindings (name, kind, arity) and to find the problem objects that need
geometry.  A domain may also name a Python function ('python:module:function');
it is imported only when the user allows it on the command line.
"""

from __future__ import annotations

from dataclasses import dataclass

BODY = "body"
ROBOT = "robot"
REGION = "region"
SLOT_KINDS = (BODY, ROBOT, REGION)

PREDICATE = "predicate"
RELATION = "relation"


@dataclass(frozen=True, slots=True)
class EvaluatorSpec:
    """An evaluator's signature.  For a relation, `slots` are the entity's kind
    followed by the kinds of the tuple's parameters."""

    name: str
    kind: str  # PREDICATE or RELATION
    slots: tuple[str, ...]
    summary: str


_SPECS = (
    # Engage phase (thesis §3.2)
    EvaluatorSpec("can-reach-object", PREDICATE, (BODY, ROBOT),
                  "a collision-free IK solution reaches an engage pose on the object with the current end effector"),
    EvaluatorSpec("hand-empty", PREDICATE, (ROBOT,), "the gripper holds nothing"),
    EvaluatorSpec("object-free", PREDICATE, (BODY,), "nothing rests on or holds the object"),
    EvaluatorSpec("has-hook", PREDICATE, (ROBOT,), "the end effector (gripper or held tool) ends in a hook"),
    EvaluatorSpec("has-flat-end", PREDICATE, (ROBOT,), "the end effector ends in a flat face"),
    EvaluatorSpec("has-sharp-end", PREDICATE, (ROBOT,), "the end effector ends in a sharp tip"),
    EvaluatorSpec("holding", PREDICATE, (BODY, ROBOT), "the object is held by the robot's gripper"),
    # Actuate phase
    EvaluatorSpec("straight-line-exists", PREDICATE, (BODY, REGION),
                  "the object can translate to the region along a collision-free straight line"),
    EvaluatorSpec("is-slidable", PREDICATE, (BODY,), "the object rests on a surface it can slide on"),
    EvaluatorSpec("is-rollable", PREDICATE, (BODY,), "the object can roll (a cylinder or sphere lying on its side)"),
    EvaluatorSpec("can-reach-pose", PREDICATE, (REGION, ROBOT),
                  "a collision-free IK solution places the end effector at the region"),
    EvaluatorSpec("object-at-pose", PREDICATE, (BODY, REGION), "the object's position lies in the region"),
    # Relations (function relations ground an action's free value, thesis §4.4.2)
    EvaluatorSpec("straight-line-poses", RELATION, (BODY, REGION),
                  "poses of the object joined to the region by a collision-free straight line"),
    EvaluatorSpec("reachable-poses", RELATION, (BODY, ROBOT), "poses of the object that the robot can reach"),
)

EVALUATORS: dict[str, EvaluatorSpec] = {spec.name: spec for spec in _SPECS}


def python_reference_error(reference: str) -> str | None:
    """Why 'python:module:function' is malformed, or None when it is well formed."""
    body = reference[len("python:"):]
    module, _, function = body.partition(":")
    parts = module.split(".")
    if not module or not function or not all(p.isidentifier() for p in parts) or not function.isidentifier():
        return f"'{reference}' is not of the form 'python:package.module:function'"
    return None


# Robot models built in: name -> what it is.  Any other robot is given by :urdf.
ROBOT_MODELS: dict[str, str] = {
    "fetch": "Fetch Robotics' mobile manipulator: 7-DOF arm, prismatic torso, parallel gripper",
}
