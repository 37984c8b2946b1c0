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

When the tree fails (a condition found false, an action that could not be
carried out), the task is planned again from the observed state and the new
tree run (BehaviorTree.CPP cannot edit a built tree), up to `replans` times.
Success means the goal conditions hold in the final simulated state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from affpddl.bt import model as btm
from affpddl.bt.btcpp import run_in_btcpp
from affpddl.model import model as m
from affpddl.planner.expansion import Act, Expander
from affpddl.planner.state import State
from affpddl.semattach.geometric import GRASP, POSE, PULL, PUSH, GeometricBackend, frame_along
from affpddl.semattach.motion import plan_path

CARRY = 0.25  # m above an approach pose: a hub for moves with a large tool in the hand
APPROACHES = (0.08, 0.13, 0.18)  # m: pre-engage offsets tried (a tool threaded through a slot needs more)
RETREAT = 0.08
LIFT = 0.15
OVERSHOOT = 0.01  # m pushed beyond the target along the stroke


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


class Executor:
    def __init__(self, domain: m.Domain, problem: m.Problem, backend: GeometricBackend, sim, *,
                 timeout: float | None = None, disturb=None) -> None:
        self.domain, self.problem, self.backend, self.sim = domain, problem, backend, sim
        self.robot = backend.robot
        self.timeout = timeout
        self.disturb = disturb  # called as disturb(sim, executed_action_count) after each action (tests)
        model_joints = tuple(self.robot.arm_joints)
        self.to_sim = [model_joints.index(j) for j in sim.arm_joints]
        self.to_model = [tuple(sim.arm_joints).index(j) for j in model_joints]
        self.home = self._home()
        self.sim.set_arm(self.angles(self.home))
        self.sim.settle(0.5)
        self.executed_count = 0
        # the planner's model of the domain: predicates evaluated, actions applied, goals read (no search)
        self.model = Expander(domain, problem, backend)
        cond_ids, act_ids = btm.leaf_ids([p.name for p in domain.predicates.values()], [a.name for a in domain.actions])
        self.predicate_of = {v: k for k, v in cond_ids.items()}
        self.action_of = {v: k for k, v in act_ids.items()}

    # ------------------------------------------------------------ the arm --
    def angles(self, q) -> np.ndarray:
        """Model configuration -> simulator joint angles (sim order)."""
        return np.asarray(self.robot.to_angles(q))[self.to_sim]

    def q_now(self) -> np.ndarray:
        return self.robot.from_angles(np.asarray(self.sim.arm_angles())[self.to_model])

    def _home(self) -> np.ndarray:
        """A raised, collision-free configuration over the robot's side of the table: the hub of every move."""
        self.backend.place(State(frozenset(self.problem.init)))
        self.robot.detach()
        for target in ((0.35, -0.35, 1.15), (0.30, 0.0, 1.20), (0.40, 0.35, 1.15)):
            res = self.robot.ik(frame_along(np.array(target), (0.0, 0.0, -1.0)), collision_free=True, starts=10)
            if res.success:
                return res.q
        raise RuntimeError("no collision-free home configuration for the arm")

    def go(self, q, allowed=()) -> bool:
        """Move to q along a collision-free joint-space path of the model (RRT-Connect), with physics."""
        path = plan_path(self.robot, self.q_now(), q)
        if path is None:
            self.sim.last_failure = "no collision-free path for the arm"
            return False
        return self.sim.move_arm([self.angles(x) for x in path[1:]], allowed=allowed)

    def line(self, pose: np.ndarray, *, check: bool = True, allowed=(), speed: float = 0.08) -> bool:
        return self.sim.move_linear(self.robot, None, pose, n=25, speed=speed, allowed=allowed,
                                    check_model_collisions=check)

    # ---------------------------------------------------------- the state --
    def observed(self, state: State) -> State:
        """The state the backend should see: held objects and facts from the execution, poses from the sim."""
        self.backend.rebase(self.sim.snapshot())
        return State(state.facts, tuple((k, v) for k, v in state.values if k[1] != POSE))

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
            return self.release(bodies[0])
        return False

    def grasp_tool(self, tool: str, state: State, following: str | None) -> bool:
        held = self.backend.tool_in_hand(tool, state)
        if held is None:
            return False
        mode = following if following in held.grasps else next(iter(held.grasps))
        g = held.grasps[mode]
        self.backend._with_tool(None, None)
        self.backend.place(state, ignore=(tool,))
        if not self.go(g.q_pre):
            return False
        if not self.line(g.pick, check=False, allowed=()):
            return False
        self.sim.attach(tool)
        self.mode = mode
        lift = g.pick.copy()
        lift[2, 3] += LIFT
        return self.line(lift, check=False)

    def pick(self, body: str, state: State) -> bool:
        sol = self.backend.reach_solution(body, self.backend.robot_name, state, GRASP)
        if sol is None:
            return False
        q, C, F = sol
        G = F @ np.linalg.inv(C)
        self.backend.place(state, ignore=(body,))
        if not self.approach(G, q, [-G[:3, 0], np.array([0.0, 0.0, 1.0])], state, ignore=(body,)):
            return False
        self.sim.attach(body)
        up = G.copy()
        up[2, 3] += LIFT
        return self.line(up, check=False)

    def approach(self, G: np.ndarray, q, offsets, state: State, ignore=()) -> bool:
        """Move to the first collision-free pose an APPROACHES distance away from G along one of `offsets`,
        then along the straight line to G."""
        self.backend.place(state, ignore=ignore)
        unreachable = False
        for distance in APPROACHES:
            for v in offsets:
                pre = G.copy()
                pre[:3, 3] += distance * np.asarray(v, dtype=float) / np.linalg.norm(v)
                res = self.robot.ik(pre, q, collision_free=True)
                if not res.success:
                    continue
                path = plan_path(self.robot, self.q_now(), res.q)
                if path is None:  # through a carrying pose high above the approach pose
                    above = pre.copy()
                    above[2, 3] += CARRY
                    up = self.robot.ik(above, res.q, collision_free=True)
                    first = plan_path(self.robot, self.q_now(), up.q) if up.success else None
                    second = plan_path(self.robot, up.q, res.q) if first is not None else None
                    path = first + second[1:] if second is not None else None
                if path is None:
                    unreachable = True
                    continue
                if self.sim.move_arm([self.angles(x) for x in path[1:]]) and self.line(G):
                    return True
                return False
        self.sim.last_failure = ("no collision-free path to an approach pose" if unreachable
                                 else "no collision-free approach pose")
        return False

    def release(self, body: str) -> bool:
        self.sim.detach()
        self.sim.settle(0.5)
        back = self.sim.gripper_pose().copy()
        back[:3, 3] -= back[:3, 0] * RETREAT
        back[2, 3] += 0.05
        self.line(back, check=False)
        return True

    def stroke(self, body: str, target: str, state: State, mode: str) -> bool:
        """Engage the body with the end effector's contact and move the contact along the motion until the
        body is at the target."""
        robot = self.backend.robot_name
        start = self.sim.body_pose(body)[:3, 3]
        goal = self.backend.target_pose(body, target, state)[:3, 3]
        candidates = []
        matched = self._matched_stroke(body, target, state, mode, start, goal)
        if matched is not None:
            candidates.append(matched)
        sol = self.backend.reach_solution(body, robot, state, mode)
        if sol is not None:
            q, C, F = sol
            candidates.append((q, C, F, F @ np.linalg.inv(C), None))
        up = np.array([0.0, 0.0, 1.0])
        for q, C, F, G, G_end in candidates:  # the stroke the planner checked first, then the engage it checked
            d = F[:3, 0].copy()
            d[2] = 0.0
            d /= np.linalg.norm(d)
            # approach: a push from behind the contact; a pull (a hook behind the body) from above or the side
            side = np.array([-d[1], d[0], 0.0])
            offsets = ([-F[:3, 0], -d + 0.5 * up, up] if mode == PUSH
                       else [up, up - 0.5 * d, side, -side, up + side, up - side])
            if self.approach(G, q, offsets, state):
                break
            if not str(self.sim.last_failure).startswith("no collision-free"):
                return False  # it moved and failed: do not try another way from wherever it is now
        else:
            return False
        distance = float((goal - start) @ d) + OVERSHOOT
        end = G.copy()
        end[:3, 3] += d * max(distance, 0.0)
        if G_end is not None:  # the end of the stroke the planner checked
            end = G_end
        self.backend.place(state, ignore=(body,))  # the body moves ahead of the contact
        if not self.line(end, speed=0.06):
            return False
        back = end.copy()
        back[:3, 3] -= d * RETREAT if mode == PUSH else -np.array([0, 0, RETREAT])
        self.line(back, check=False)
        self.sim.settle(0.5)
        return True

    def _matched_stroke(self, body: str, target: str, state: State, mode: str, start, goal):
        """The stroke whose end the planner checked (canReachPose: the contact behind the body arrived at the
        target), begun the same way (pitch, roll, height) where the body is now: (q, C, F, G, G_end) or None."""
        end = self.backend.pose_solution(target, self.backend.robot_name, state, mode)
        if end is None:
            return None
        q1, C, F1 = end
        d = F1[:3, 0].copy()
        d[2] = 0.0
        d /= np.linalg.norm(d)
        F = F1.copy()
        F[:3, 3] -= d * float((goal - start) @ d)
        G = F @ np.linalg.inv(C)
        self.backend.place(state)
        res = self.robot.ik(G, q1, collision_free=True)
        if not res.success:
            return None
        return res.q, C, F, G, F1 @ np.linalg.inv(C)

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
                    return ExecutionResult(False, self.goals(state), runs, f"re-planning found no plan: {result.reason}")
            run, state = self.run_tree(result.tree, result.plan, state)
            runs.append(run)
            result = None
            if run.status == "SUCCESS":
                break
        goals = self.goals(state)
        ok = all(v for _, v in goals)
        return ExecutionResult(ok, goals, runs, "" if ok else (runs[-1].failure or "a goal condition does not hold"))
