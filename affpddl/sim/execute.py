"""Executing a planned tree in simulation: BehaviorTree.CPP ticks it, PyBullet moves.

`execute(task, backend, sim)` plans the task (Algorithm 2, the same call as
`affpddl plan`), runs the tree exactly as `affpddl plan` writes it -- the same
XML, ports and numbers included -- in BehaviorTree.CPP (the C++ runner of
examples/btcpp, its leaves answered from here: affpddl.bt.remote), and
implements its leaves against the simulated world.  A leaf knows only what
BT.CPP hands it: its ID and its ports.  Its arguments are the ports named after
the PDDL parameters; a sampled pose is known by its declared name and the
numbers of its `<param>_pose` port; a tool grasp is the held grasp whose
tool-in-gripper transform is the leaf's `tool_in_gripper`.  The motions' poses
(a pick's grasp, a stroke's engage and end) are still the backend's answers in
the observed state, not the ports' numbers: those are the predicted state's,
and where physics left a body elsewhere they are stale (the `stroke` port's
numbers left pull-skillet's can 7 cm off its region):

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
  the remaining way, from the arm's present IK branch where it has one; when
  the last leaves it outside the target, the action fails (FAILURE: the
  tree's next alternative runs, or the task is planned again).

The executor's model checks are the backend's: given a backend that ignores a
held tool's collisions (`backend_for(..., ignore_collisions=True)`, `affpddl
simulate --ignore-collisions`, a diagnostic), it moves the tool without
checking it against anything, and physics alone decides whether it passes
(tests/test_counterfactual.py: a handle too thick for the slot jams in it).

When the tree fails (a condition found false, an action that could not be
carried out, no alternative left), or succeeds while a goal condition does not
hold in the world as observed at the end, the task is planned again from the
observed state and the new tree run (BehaviorTree.CPP cannot edit a built
tree), up to `replans` times: a body the hand closed on in a failed action is
let go at once (the state does not have it held), a tool in the hand is put
back before the re-plan (`Executor.put_down`), and a re-plan that reaches its
limit ends the run as a limit (`ExecutionResult.limit`), never as an
exception.  Success means the goal conditions hold in the final simulated state.

The leaves live in modules of their own: affpddl.sim.taking (the arm's moves, reaching, grasping a tool, picking
up and releasing) and affpddl.sim.strokes (pushes and pulls); this module runs the trees and re-plans.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from affpddl.bt import contract
from affpddl.bt import model as btm
from affpddl.bt.remote import run_emitted
from affpddl.bt.xml import to_xml
from affpddl.model import model as m
from affpddl.planner.expansion import Act, Expander
from affpddl.planner.regression import SearchLimit
from affpddl.model.state import State
from affpddl.semattach.backend import GeometricBackend
from affpddl.semattach.contract import BOUNDEDNESS, POSE, PULL, PUSH
from affpddl.semattach.strokeplan import near
from affpddl.planner import ports as numbers
from affpddl.sim.strokes import Stroking
from affpddl.sim.taking import RETREAT, Taking

FALSE = "false"  # the boundedness of a body nobody holds, and of an empty hand
SAME_GRASP = 0.01  # m (+ 0.1 m per radian): a candidate grasp this near a leaf's tool_in_gripper is the one it names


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
    limit: bool = False  # a re-plan reached its limit (time or expansions)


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
        self.params_of = {cond_ids[p.name]: btm.port_names([x.name for x in p.params])
                          for p in domain.predicates.values()}
        self.params_of.update({act_ids[a.name]: btm.port_names([x.name for x in a.params]) for a in domain.actions})
        self.specs = contract.node_specs(domain)
        self.leaf_ports: dict[str, str] = {}  # the running action's ports, as BT.CPP read them

    # ------------------------------------------------------------ leaves --
    def arguments(self, leaf: btm.Leaf) -> tuple[str, ...]:
        """The leaf's PDDL arguments: its ports named after the parameters.  A sampled pose's declared name is
        made known to the backend with the numbers of its `<param>_pose` port."""
        ports = dict(leaf.ports)
        names = self.params_of[leaf.id]
        for n in names:
            pose = ports.get(f"{n}_pose")
            where = ports.get(n)
            if pose is not None and where is not None and where not in self.backend.world.regions:
                self.backend.sampled[where] = _matrix(numbers.parse_pose(pose))
        return tuple(ports[n] for n in names)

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

    def _let_go_unplanned(self, state: State) -> None:
        """After a failed action: a body the hand closed on although the state does not have it held (a grasp
        made, then the lift that ends the action failed) is let go where it is, so that the hand is what the
        state says (empty) when the tree goes on or the task is planned again -- else a re-plan would take it
        again with the hand already closed on it."""
        held = self.sim.held()
        if held is None or self.backend.held_tool(self.backend.robot_name, self.observed(state)) == held:
            return
        self.sim.detach()
        self.grasps.pop(held, None)
        self.backend.pinned.pop(held, None)
        self.sim.settle(0.5)
        back = self.sim.gripper_pose().copy()
        back[:3, 3] -= back[:3, 0] * RETREAT
        back[2, 3] += 0.05
        self.line(back, check=False)  # the open hand backs off the body (as a release does)

    # ------------------------------------------------------------ actions --
    def run_action(self, leaf: btm.Action, state: State, following: str | None) -> State | None:
        name = self.action_of[leaf.id]
        action = next(a for a in self.domain.actions if a.name == name)
        args = self.arguments(leaf)
        binding = dict(zip((p.name.lower() for p in action.params), args))
        obs = self.observed(state)
        self.leaf_ports = dict(leaf.ports)
        try:
            ok = self._perform(name, binding, obs, following)
        finally:
            self.leaf_ports = {}
        if not ok:
            self._let_go_unplanned(state)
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
            mode, k = self._grasp_choice(bodies[0], state, following)
            with self.backend.trying_candidate(bodies[0], state, mode, k):
                return self.grasp_tool(bodies[0], state, mode)
        if motion == "pick" and bodies:
            return self.pick(bodies[0], state)
        if motion == "release" and bodies:
            return self.release(bodies[0], state)
        return False

    def port_pose(self, name: str):
        """The running action's pose port `name` as a 4x4 matrix (a pose list: its poses), or None."""
        text = self.leaf_ports.get(name)
        if not text:
            return None
        poses = [_matrix(p) for p in numbers.parse_poses(text)]
        return poses if "|" in text else poses[0]

    def _grasp_choice(self, tool: str, state: State, following: str | None) -> tuple[str | None, int | None]:
        """(mode, candidate) of the grasp the tool is taken with: the held tool's candidate (tooluse.ToolUse, any
        mode, any rank) whose tool-in-gripper transform is nearest the leaf's `tool_in_gripper` port, within
        SAME_GRASP; else the grasp kept for the motion of the action that follows (candidate None).  Not only the
        kept ones: the tool where it lies in the observed world may be ranked afresh (it settled a little off
        the pose it was planned at), and its kept grasp is then the first candidate again, not the one the plan
        chose (a re-plan that kept the second because the first no longer reached)."""
        T = self.port_pose("tool_in_gripper")
        held = self.backend.tool_in_hand(tool, state) if T is not None else None
        best, choice = SAME_GRASP, None
        for mode, found in (held.candidates.items() if held is not None else ()):
            for k, g in enumerate(found):
                G = np.asarray(g.T_tool_in_gripper, dtype=float)
                c = (np.trace(G[:3, :3].T @ T[:3, :3]) - 1.0) / 2.0
                gap = float(np.linalg.norm(G[:3, 3] - T[:3, 3])) + 0.1 * math.acos(max(-1.0, min(1.0, c)))
                if gap < best:
                    best, choice = gap, (mode, k)
        if choice is not None:
            return choice
        return (self.motion_of(following) if following else None), None

    # ---------------------------------------------------------- the tree --
    def emitted(self, result, expander: Expander) -> btm.Tree:
        """The tree `affpddl plan` writes for a search result: its leaves with the planner's numbers."""
        return numbers.with_ports(result.tree, self.domain, numbers.geometry_of(expander, result, self.backend))

    def run_tree(self, tree: btm.Tree, plan, state: State) -> tuple[Run, State]:
        """Run the tree's XML -- `affpddl plan`'s, ports included -- in BehaviorTree.CPP from `state`."""
        run = Run(tree, plan)
        order = [name for name, _ in plan]
        began: dict[tuple, tuple] = {}  # (leaf id, arguments) -> (the world, the hand's state) it last began in

        def condition_fn(leaf, s):
            atom = m.Atom(self.predicate_of[leaf.id], self.arguments(leaf))
            return self.model.holds(atom, self.observed(s))

        def action_fn(leaf, s):
            k = len(run.executed)
            following = order[k + 1] if k + 1 < len(order) else None
            key = (leaf.id, self.arguments(leaf))
            world = (self.sim.snapshot(), self.sim.held())
            if key in began and _same_world(began[key], world):
                # it ran from this very world before and the tree came back to it: run again it would do the
                # same (the tree cycling through actions that each succeed, e.g. a tool taken and dropped while
                # a condition stays false); its FAILURE lets the tree's next alternative run, or a re-plan
                run.failure = (f"{leaf.id} would run again from the world it ran from before in this tree "
                               "(no progress)")
                return None
            began[key] = world
            new = self.run_action(leaf, s, following)
            if new is None:
                run.failure = f"{leaf.id} could not be carried out" + (
                    f" ({self.sim.last_failure})" if self.sim.last_failure else "")
                return None
            run.executed.append(leaf.id)
            return new

        outcome = run_emitted(to_xml(tree, self.specs), condition_fn, action_fn, state, max_ticks=200)
        run.status = outcome.status.name
        final = outcome.trace[-1].state if outcome.trace else state
        return run, final

    def goals(self, state: State) -> list[tuple[str, bool]]:
        out = []
        for atom, negated in self.model.goal_conditions():
            ok = self.model.holds(atom, self.observed(state)) != negated
            out.append((f"({'not ' if negated else ''}{atom.predicate} {' '.join(atom.args)})", ok))
        return out

    def put_down(self, state: State) -> State:
        """Before a re-plan: a tool in the hand is let go as the domain's release action does (put back where it
        was taken from, `Taking.release`), and the state is that action's; the state unchanged when the hand
        holds no tool or no release action applies.  The task is then planned again from an empty hand, as it
        was the first time: from a held tool whose grasp no longer reaches (the body moved, the stroke stopped
        short) the search regresses to taking the tool again, which needs the hand it holds the tool in empty,
        and backtracks over every sampled pose before it gives up (measured on a pick-via-pull cell of the
        bundled grid: 18 expansions and 15 backtracks in the 60 s limit, against 4 expansions for the first
        plan)."""
        held = self.sim.held()
        if held is None or held not in self.grasps:
            return state
        robot = self.backend.robot_name
        of_robot = self.model.types.get(robot.lower(), ())
        for action in self.domain.actions:
            if self.motion_of(action.name) != "release":
                continue
            args = tuple(robot if of_robot and self.domain.types.is_subtype(of_robot, p.types) else held
                         for p in action.params)
            act = Act(action, args, 0)
            obs = self.observed(state)
            if not all(self.model.holds(a, obs) != neg for a, neg in self.model.preconditions(act)):
                continue
            if not self.release(held, obs):
                return state
            self.executed_count += 1
            return self.model.apply(act, state)
        return state

    def execute(self, *, replans: int = 2, first=None) -> ExecutionResult:
        """Run `first` -- a Plan (affpddl.api: its tree as `affpddl plan` wrote it) or the search's result for
        the problem's initial state -- and re-plan from the observed state when a tree fails, at most `replans`
        times, a tool in the hand put down first (`put_down`).  A re-plan that reaches its limit (`timeout`
        seconds from its start) or finds no plan ends the run: not a success, with the reason."""
        state = State(frozenset(self.problem.init))
        runs: list[Run] = []
        tree, plan = None, None
        if first is not None:
            if hasattr(first, "steps"):  # a Plan: its tree as written
                tree, plan = first.tree, first.result.plan
            else:
                tree, plan = self.emitted(first, self.model), first.plan
        for attempt in range(replans + 1):
            if tree is None:
                state = self.put_down(state)
                expander = Expander(self.domain, self.problem, self.backend, timeout=self.timeout,
                                    initial=self.observed(state))
                try:
                    result = expander.solve()
                except SearchLimit as exc:
                    return ExecutionResult(False, self.goals(state), runs, f"re-planning reached a limit: {exc}",
                                           limit=True)
                if not result.found:
                    return ExecutionResult(False, self.goals(state), runs,
                                           f"re-planning found no plan: {result.reason}")
                tree, plan = self.emitted(result, expander), result.plan
            run, state = self.run_tree(tree, plan, state)
            runs.append(run)
            tree = None
            if run.status == "SUCCESS":
                if all(ok for _, ok in self.goals(state)):
                    break
                # the tree's root succeeded on a reading the world no longer gives: planned again from it
                run.failure = "the tree succeeded, but a goal condition does not hold in the world"
        goals = self.goals(state)
        ok = all(v for _, v in goals)
        return ExecutionResult(ok, goals, runs, "" if ok else (runs[-1].failure or "a goal condition does not hold"))


def _same_world(a: tuple, b: tuple) -> bool:
    """Two (bodies' poses, held body) readings of the simulated world are the same: the same body held, every
    body where it was within the tolerance a checked stroke's world is taken for the same in (strokeplan.near)."""
    (poses_a, held_a), (poses_b, held_b) = a, b
    return held_a == held_b and set(poses_a) == set(poses_b) and all(near(T, poses_b[k]) for k, T in poses_a.items())


def _matrix(pose) -> np.ndarray:
    """A 4x4 matrix of seven numbers x, y, z, qx, qy, qz, qw."""
    x, y, z, qx, qy, qz, qw = pose
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
                 [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
                 [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]]
    T[:3, 3] = (x, y, z)
    return T
