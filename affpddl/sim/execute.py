"""Executing a planned tree in simulation: BehaviorTree.CPP ticks it, PyBullet moves.

`execute(task, backend, sim)` plans the task (Algorithm 2, the same call as
`affpddl plan`), runs the tree in BehaviorTree.CPP (affpddl.bt.btcpp), and
implements its leaves against the simulated world:

- a condition is the domain's predicate evaluated by the geometric backend in
  the *observed* state: the symbolic facts and held objects the executed
  actions produced, the bodies where the simulator has them now;
- an action moves the simulated arm: collision-free IK waypoints from the
  backend (the same engage, grasp and contact frames the planner checked),
  joint-space moves through a safe home configuration, Cartesian lines for
  approaches, strokes and retreats; a grasp is a fixed constraint; bodies move
  only because something touches them.
- the motions are checked in the planner's robot model with one addition: a
  held tool must also stay clear of the robot's own links (the planner's
  reach checks leave that pair out; a long tool pulled toward the robot can
  meet its torso).  When the planner's stroke fails that check, or cannot be
  approached, the executor tries the end effector's other engage frames on the
  body for the same motion, then those frames turned about the vertical (the
  shaft swung aside).  The open hand passes around the part it closes on (the
  model's fingers are fixed closed), so a grasp takes the tool as planned, and
  the tool's model stays that grasp while it is held (`GeometricBackend.pinned`:
  the backend would otherwise judge the tool again when a body moves, against
  the prototype of the moved body, and could hold it otherwise in the model
  than in the hand: paths checked in the model then swept the real tool
  through the can).  A tool let go is first put back where it was taken from,
  where the planner's model has it after the release.
- a stroke closes the engage gap (the contact starts ENGAGE_GAP off the body)
  before the body moves, so it ends where the target is (a sampled pose allows
  0.01 m); when it leaves the body short or aside, the next stroke runs along
  the remaining way, from the arm's present IK branch where it has one.

The executor's model checks are the backend's: given a backend that ignores a
held tool's collisions (`backend_for(..., ignore_collisions=True)`, `affpddl
simulate --ignore-collisions`, a diagnostic), it moves the tool without
checking it against anything, and physics alone decides whether it passes
(tests/test_counterfactual.py: a handle too thick for the slot jams in it).

When the tree fails (a condition found false, an action that could not be
carried out), the task is planned again from the observed state and the new
tree run (BehaviorTree.CPP cannot edit a built tree), up to `replans` times.
Success means the goal conditions hold in the final simulated state.

The leaves live in modules of their own: affpddl.sim.taking (the arm's moves, reaching, grasping a tool, picking
up and releasing) and affpddl.sim.strokes (pushes and pulls); this module runs the trees and re-plans.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from affpddl.bt import model as btm
from affpddl.bt.btcpp import run_in_btcpp
from affpddl.model import model as m
from affpddl.planner.expansion import Act, Expander
from affpddl.model.state import State
from affpddl.semattach.backend import GeometricBackend
from affpddl.semattach.contract import BOUNDEDNESS, POSE, PULL, PUSH
from affpddl.sim.strokes import Stroking
from affpddl.sim.taking import Taking

FALSE = "false"  # the boundedness of a body nobody holds, and of an empty hand


@dataclass
class Run:
    """One executed tree: its actions in order, the BT.CPP status, why it stopped."""

    tree: btm.Tree
    plan: list[tuple[str, tuple[str, ...]]]
    executed: list[str] = field(default_factory=list)
    status: str = ""
    failure: str = ""


@dataclass
class ExecutionResult:
    success: bool
    goals: list[tuple[str, bool]]  # each goal condition and whether it holds at the end
    runs: list[Run]
    reason: str = ""


class Executor(Stroking, Taking):
    """Runs a task's trees in a simulated world (module docstring); its leaves are `Taking`'s and `Stroking`'s."""

    def __init__(self, domain: m.Domain, problem: m.Problem, backend: GeometricBackend, sim, *,
                 timeout: float | None = None, disturb=None) -> None:
        self.domain, self.problem, self.backend, self.sim = domain, problem, backend, sim
        self.robot = backend.robot
        self.timeout = timeout
        self.disturb = disturb  # called as disturb(sim, executed_action_count) after each action (tests)
        model_joints = tuple(self.robot.arm_joints)
        self.to_sim = [model_joints.index(j) for j in sim.arm_joints]
        self.to_model = [tuple(sim.arm_joints).index(j) for j in model_joints]
        self.backend.pinned.clear()  # nothing is in the hand yet
        self.grasps: dict = {}  # tool -> the grasp it was taken with (grasps.Grasp)
        self.ran: list = []  # the checked strokes' lines run, (motion, model angles) (affpddl.sim.strokes)
        self.home = self._home()
        self.sim.set_arm(self.angles(self.home))
        self.sim.settle(0.5)
        self.executed_count = 0
        # the planner's model of the domain: predicates evaluated, actions applied, goals read (no search)
        self.model = Expander(domain, problem, backend)
        cond_ids, act_ids = btm.leaf_ids([p.name for p in domain.predicates.values()], [a.name for a in domain.actions])
        self.predicate_of = {v: k for k, v in cond_ids.items()}
        self.action_of = {v: k for k, v in act_ids.items()}

    # ---------------------------------------------------------- the state --
    def observed(self, state: State) -> State:
        """The state the backend should see: facts from the execution, poses from the sim, and what the hand
        holds from the sim too — a tool that left the hand (knocked out, slipped) is no longer held."""
        held = self.sim.held()  # held where the grasp took it: the planned grasp stays the model of it
        self.backend.rebase({k: v for k, v in self.sim.snapshot().items() if k != held})
        observed = State(state.facts, tuple((k, v) for k, v in state.values if k[1] != POSE))
        robot = self.backend.robot_name
        believed = self.backend.held_tool(robot, observed)
        if believed is not None and believed != held:
            self.backend.pinned.pop(believed, None)
            observed = observed.with_values({(believed, BOUNDEDNESS): FALSE, (robot, BOUNDEDNESS): FALSE})
        return observed

    # ------------------------------------------------------------ actions --
    def run_action(self, leaf: btm.Action, state: State, following: str | None) -> State | None:
        name = self.action_of[leaf.id]
        action = next(a for a in self.domain.actions if a.name == name)
        args = tuple(v for _, v in leaf.ports)
        binding = dict(zip((p.name.lower() for p in action.params), args))
        obs = self.observed(state)
        ok = self._perform(name, binding, obs, following)
        if not ok:
            return None
        self.executed_count += 1
        new = self.model.apply(Act(action, args, 0), state)
        if self.disturb is not None:
            self.disturb(self.sim, self.executed_count)
        return new

    def motion_of(self, name: str) -> str:
        """What an action does physically, read from its RelationTuples and the evaluators its preconditions
        bind: a pose equality is a stroke (a pull when it needs a hook, else a push); affordance inheritance
        of the end effector is a tool grasp; boundedness made true a pick-up, made false a release."""
        action = next(a for a in self.domain.actions if a.name == name)
        relations = {(t.disposition.lower(), t.relation.lower(), str(t.params[0]).lower() if t.params else "")
                     for t in action.semantics}
        if any(d == "pose" and r == "equality" for d, r, _ in relations):
            needs = {self.domain.attachments[a.predicate.lower()].evaluator for a in m.atoms_of(action.precondition)
                     if a.predicate.lower() in self.domain.attachments}
            return PULL if "has-hook" in needs else PUSH
        if any(r == "affinh" for _, r, _ in relations):
            return "tool"
        if ("boundedness", "equality", "true") in relations:
            return "pick"
        if ("boundedness", "equality", "false") in relations:
            return "release"
        return "none"

    def _perform(self, name: str, binding: dict, state: State, following: str | None) -> bool:
        bodies = [v for v in binding.values() if v in self.backend.world.bodies]
        target = next((v for v in binding.values() if v in self.backend.world.regions or v in self.backend.sampled),
                      None)
        motion = self.motion_of(name)
        if motion in (PUSH, PULL) and bodies and target is not None:
            return self.stroke(bodies[0], target, state, motion)
        if motion == "tool" and bodies:
            return self.grasp_tool(bodies[0], state, self.motion_of(following) if following else None)
        if motion == "pick" and bodies:
            return self.pick(bodies[0], state)
        if motion == "release" and bodies:
            return self.release(bodies[0], state)
        return False

    # ---------------------------------------------------------- the tree --
    def run_tree(self, tree: btm.Tree, plan, state: State) -> tuple[Run, State]:
        run = Run(tree, plan)
        order = [name for name, _ in plan]

        def condition_fn(leaf, s):
            atom = m.Atom(self.predicate_of[leaf.id], tuple(v for _, v in leaf.ports))
            return self.model.holds(atom, self.observed(s))

        def action_fn(leaf, s):
            k = len(run.executed)
            following = order[k + 1] if k + 1 < len(order) else None
            new = self.run_action(leaf, s, following)
            if new is None:
                run.failure = f"{leaf.id} could not be carried out" + (
                    f" ({self.sim.last_failure})" if self.sim.last_failure else "")
                return None
            run.executed.append(leaf.id)
            return new

        outcome = run_in_btcpp(tree, condition_fn, action_fn, state, max_ticks=200)
        run.status = outcome.status.name
        final = outcome.trace[-1].state if outcome.trace else state
        return run, final

    def goals(self, state: State) -> list[tuple[str, bool]]:
        out = []
        for atom, negated in self.model.goal_conditions():
            ok = self.model.holds(atom, self.observed(state)) != negated
            out.append((f"({'not ' if negated else ''}{atom.predicate} {' '.join(atom.args)})", ok))
        return out

    def execute(self, *, replans: int = 2, first=None) -> ExecutionResult:
        state = State(frozenset(self.problem.init))
        runs: list[Run] = []
        result = first
        for attempt in range(replans + 1):
            if result is None:
                expander = Expander(self.domain, self.problem, self.backend, timeout=self.timeout,
                                    initial=self.observed(state))
                result = expander.solve()
                if not result.found:
                    return ExecutionResult(False, self.goals(state), runs,
                                           f"re-planning found no plan: {result.reason}")
            run, state = self.run_tree(result.tree, result.plan, state)
            runs.append(run)
            result = None
            if run.status == "SUCCESS":
                break
        goals = self.goals(state)
        ok = all(v for _, v in goals)
        return ExecutionResult(ok, goals, runs, "" if ok else (runs[-1].failure or "a goal condition does not hold"))
