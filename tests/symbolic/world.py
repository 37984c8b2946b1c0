"""A symbolic stand-in for the geometry: the tool-use domain's evaluators as tables.

It implements the built-in evaluator names of domains/tooluse.pddl through the
planner's attachment interface (affpddl.semattach.interface), reading only the
predicted state: where each object is (its pose value, or its initial place),
which tool the robot holds (its eeconfig), what is bound.  The tables say what
geometry would: which places the bare gripper reaches, which the held tool
reaches, which tools have a hook or a flat end, which straight lines are free.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from affpddl.model.state import State
from affpddl.semattach.interface import FunctionBackend


@dataclass
class World:
    places: dict[str, str]  # object -> where it is initially
    near: set[str]  # places the bare gripper reaches
    tool_reach: dict[str, set[str]]  # tool -> places it reaches when held
    hooks: set[str] = field(default_factory=set)
    flat_ends: set[str] = field(default_factory=set)
    lines: set[tuple[str, str]] = field(default_factory=set)  # free straight lines (from, to)
    slidable: set[str] = field(default_factory=set)

    def place(self, obj: str, state: State) -> str:
        return state.value(obj, "pose", self.places.get(obj, "nowhere"))

    def held(self, robot: str, state: State) -> str | None:
        tool = state.value(robot, "eeconfig")
        return tool if tool and state.value(tool, "boundedness") == "true" else None

    def reaches(self, robot: str, place: str, state: State) -> bool:
        tool = self.held(robot, state)
        if tool is None:
            return place in self.near
        return place in self.tool_reach.get(tool, set())

    def backend(self) -> FunctionBackend:
        w = self

        def can_reach_object(args, state):
            obj, robot = args
            if state.value(obj, "boundedness") == "true":
                return False
            return w.reaches(robot, w.place(obj, state), state)

        def hand_empty(args, state):
            return state.value(args[0], "boundedness", "false") != "true"

        def holding(args, state):
            obj, robot = args
            return state.value(obj, "boundedness") == "true" and state.value(robot, "boundedness") == "true"

        return FunctionBackend(
            {
                "object-at-pose": lambda args, s: w.place(args[0], s) == args[1],
                "straight-line-exists": lambda args, s: (w.place(args[0], s), args[1]) in w.lines,
                "can-reach-object": can_reach_object,
                "can-reach-pose": lambda args, s: w.reaches(args[1], args[0], s),
                "has-hook": lambda args, s: w.held(args[0], s) in w.hooks,
                "has-flat-end": lambda args, s: w.held(args[0], s) in w.flat_ends,
                "is-slidable": lambda args, s: args[0] in w.slidable,
                "is-rollable": lambda args, s: False,
                "object-free": lambda args, s: s.value(args[0], "boundedness", "false") != "true",
                "hand-empty": hand_empty,
                "holding": holding,
            },
            {
                "straight-line-poses": lambda entity, params, s: sorted(a for a, b in w.lines if b == params[0]),
                "reachable-poses": lambda entity, params, s: sorted(w.near),
            },
        )
