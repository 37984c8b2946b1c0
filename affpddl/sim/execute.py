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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from affpddl.bt import model as btm
from affpddl.bt.btcpp import run_in_btcpp
from affpddl.model import model as m
from affpddl.planner.expansion import Act, Expander
from affpddl.model.state import State
from affpddl.semattach.backend import GeometricBackend
from affpddl.semattach.contract import BOUNDEDNESS, GRASP, POSE, PULL, PUSH
from affpddl.semattach.hand import HeldTool
from affpddl.semattach.motions import ENGAGE_GAP, Collisions, Motion, execute, frame_along, plan

FALSE = "false"  # the boundedness of a body nobody holds, and of an empty hand
CARRY = 0.25  # m above an approach pose: a hub for moves with a large tool in the hand
APPROACHES = (0.08, 0.13, 0.18)  # m: pre-engage offsets tried (a tool threaded through a slot needs more)
RETREAT = 0.08
RRT_TRIES = 3  # approach candidates given to the RRT when none is joined by straight segments
RRT_ITERATIONS = 300  # per approach candidate (a feasible one is found in a few dozen)
APPROACH_SPEED = 0.08  # m/s of the gripper on an approach line
STROKE_TRIES = 2  # strokes of one push or pull action, each from where the last left the body
STROKES = 300  # engage frames tried beyond the planner's when its strokes cannot be carried out
YAWS = tuple(math.radians(a) for a in (20.0, -20.0, 35.0, -35.0))  # turns of an engage frame tried after it
LIFT = 0.15
PUT_DOWN = 0.01  # m above where it was taken from that a tool is let go
OVERSHOOT = 0.01  # m pushed beyond a region's centre along the stroke
SHORTER = (0.0, 0.02, 0.04)  # m short of a region's centre a stroke may end when the arm reaches no further
ALIGNED = math.cos(math.radians(20.0))  # a stroke whose direction is farther than this from the body's way is not tried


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
        self.backend.pinned.clear()  # nothing is in the hand yet
        self.grasps: dict = {}  # tool -> the grasp it was taken with (grasps.Grasp)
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
        motion = plan(self.robot, self.q_now(), q)
        if motion is None:
            self.sim.last_failure = "no collision-free path for the arm"
            return False
        return execute(motion, self.sim, self.angles, allowed=allowed)

    def line(self, pose: np.ndarray, *, check: bool = True, allowed=(), speed: float = 0.08) -> bool:
        """A Cartesian line of the gripper to pose, checked in the model (with a held tool against the robot
        too) unless not `check`."""
        return self.sim.move_linear(self.robot, None, pose, n=25, speed=speed, allowed=allowed,
                                    check_model_collisions=check, collides=Collisions(self.robot, self.q_now()))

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

    def grasp_tool(self, tool: str, state: State, following: str | None) -> bool:
        held = self.backend.tool_in_hand(tool, state)
        if held is None:
            return False
        mode = following if following in held.grasps else next(iter(held.grasps))
        g = held.grasps[mode]
        self.backend.hand.empty()
        self.backend.place(state, ignore=(tool,))
        if not self.go(g.q_pre):
            return False
        self.sim.reach_around(tool)  # the open fingers pass around the part they close on
        path = self.sim.linear_path(self.robot, None, g.pick, n=25, check_model_collisions=False)
        if path is not None:
            moved = self._glide(path, float(np.linalg.norm(g.pick[:3, 3] - self.sim.gripper_pose()[:3, 3])))
        else:  # no continuous IK along the line (a limit on the way): the grasp's own configuration, directly
            moved = g.q is not None and self.sim.move_arm([self.angles(g.q)])
        if not moved:
            self.sim.withdraw()
            return False
        self.sim.attach(tool)
        self.mode = mode
        self.grasps[tool] = g
        self._pin(tool, held, g)
        return self._lift(g.pick)

    def _glide(self, path, length: float) -> bool:
        """Move along a Cartesian line's checked waypoints (`SimWorld.linear_path`) at APPROACH_SPEED, the
        line `length` m long: from rest to rest at constant speed, for approaches, lifts and retreats."""
        steps = max(1, math.ceil(length / (len(path) - 1) / APPROACH_SPEED / self.sim.time_step))
        return self.sim.move_arm(path[1:], steps, smooth=False)

    def _pin(self, tool: str, held: HeldTool, g) -> None:
        """From now on the backend's model of the tool in the hand is the grasp taken: its modes held the same
        way (the same tool-in-gripper transform), with their contacts.  Left to itself the backend would judge
        the tool again whenever a body moved (the prototype's targets move with it) and might hold it otherwise
        in the model than it is held in the hand."""
        same = [k for k, v in held.grasps.items()
                if np.allclose(v.T_tool_in_gripper, g.T_tool_in_gripper, atol=1e-9)]
        self.backend.pinned[tool] = HeldTool(tool, {k: held.grasps[k] for k in same},
                                             {k: held.contacts[k] for k in same if k in held.contacts})
        self.backend.hand.refresh()  # attach the pinned grasp's geometry on the next check

    def _lift(self, pose: np.ndarray) -> bool:
        """Straight up from pose by LIFT, or less where the arm's reach ends below that."""
        for h in (LIFT, 0.6 * LIFT, 0.3 * LIFT):
            lift = pose.copy()
            lift[2, 3] += h
            path = self.sim.linear_path(self.robot, None, lift, n=25, check_model_collisions=False)
            if path is not None:
                return self._glide(path, h)
        return False

    def pick(self, body: str, state: State) -> bool:
        sol = self.backend.reach_solution(body, self.backend.robot_name, state, GRASP)
        if sol is None:
            return False
        q, C, F = sol
        G = F @ np.linalg.inv(C)
        self.backend.place(state, ignore=(body,))
        if not self.approach(G, q, [-G[:3, 0], np.array([0.0, 0.0, 1.0])], state, ignore=(body,), take=body):
            self.sim.withdraw()
            return False
        self.sim.attach(body)
        return self._lift(G)

    def approach(self, G: np.ndarray, q, offsets, state: State, ignore=(), take: str | None = None) -> bool:
        """Move to a collision-free pose an APPROACHES distance away from G along one of `offsets` from which
        the straight line into G is collision-free, then along that line; when no such pose can be reached (a
        large tool at the edge of the arm's reach has no room to back off), along a collision-free joint-space
        path into G's configuration q itself.  Paths are first sought as straight joint-space segments (with a
        carrying pose above), for every candidate in order, then with the RRT (at most RRT_TRIES candidates, the
        pre-poses farthest off G first).
        `take`: a body to grasp at G; the open hand passes around it on the last move in (`reach_around`)."""
        self.backend.place(state, ignore=ignore)
        here = self.q_now()
        candidates = []  # (configuration to reach, its pose, the checked line from it into G or None)
        for distance in APPROACHES:
            for v in offsets:
                pre = G.copy()
                pre[:3, 3] += distance * np.asarray(v, dtype=float) / np.linalg.norm(v)
                res = self.robot.ik(pre, q, collision_free=True)
                line = None if not res.success else \
                    self.sim.linear_path(self.robot, res.q, G, n=25, collides=Collisions(self.robot, here))
                if line is not None:  # else no pose there, or no collision-free straight line from it into G
                    candidates.append((res.q, pre, line))
        if not Collisions(self.robot, here)(q):
            candidates.append((q, G, None))
        if not candidates:
            self.sim.last_failure = "no collision-free approach pose"
            return False
        for rrt in (False, True):
            # the RRT first toward the pre-poses farthest off G: in freer space, it joins them more easily
            order = candidates if not rrt else sorted(
                candidates, key=lambda c: -float(np.linalg.norm(c[1][:3, 3] - G[:3, 3])))
            for k, (target, pose, line) in enumerate(order):
                if rrt and k >= RRT_TRIES:
                    break
                motion = self._path_to(target, pose, rrt)
                if motion is None:
                    continue
                if line is None:  # the motion goes into G itself
                    if take is not None:
                        self.sim.reach_around(take)
                    return execute(motion, self.sim, self.angles)
                if not execute(motion, self.sim, self.angles):
                    return False
                if take is not None:
                    self.sim.reach_around(take)
                return self._glide(line, float(np.linalg.norm(G[:3, 3] - pose[:3, 3])))  # the line checked there
        self.sim.last_failure = "no collision-free path to an approach pose"
        return False

    def _path_to(self, q, pose: np.ndarray, rrt: bool = True) -> Motion | None:
        """A collision-free joint-space motion from here to q (the arm at `pose`): unless `rrt`, a straight
        segment, or two through a carrying pose CARRY above it; with `rrt`, RRT-Connect (RRT_ITERATIONS)."""
        if rrt:
            return plan(self.robot, self.q_now(), q, iterations=RRT_ITERATIONS)
        motion = plan(self.robot, self.q_now(), q, iterations=0)
        if motion is None:
            above = pose.copy()
            above[2, 3] += CARRY
            up = self.robot.ik(above, q, collision_free=True)
            first = plan(self.robot, self.q_now(), up.q, iterations=0) if up.success else None
            second = plan(self.robot, up.q, q, iterations=0) if first is not None else None
            motion = first.then(second) if second is not None else None
        return motion

    def release(self, body: str, state: State) -> bool:
        """Let go of the body: a tool is first put back where it was taken from (`_put_back`), where the
        planner's model has it once released (it knows no other pose for it), unless something lies there now;
        then the hand opens and withdraws."""
        put = body in self.grasps and self._put_back(body, self.grasps[body], state)
        self.grasps.pop(body, None)
        self.sim.detach()
        self.backend.pinned.pop(body, None)
        self.sim.settle(0.5)
        if put:
            self._lift(self.sim.gripper_pose())
            return True
        back = self.sim.gripper_pose().copy()
        back[:3, 3] -= back[:3, 0] * RETREAT
        back[2, 3] += 0.05
        self.line(back, check=False)
        return True

    def _put_back(self, tool: str, g, state: State) -> bool:
        """Carry the held tool to above the pose it was grasped at (a collision-free path with the tool) and
        lower it there to PUT_DOWN above its support; False (nothing moved, or the arm stopped) when that pose
        is taken by another body or cannot be reached."""
        self.backend.place(state)
        if self.backend.world.collides(tool, self.backend.base_poses[tool], self.backend.poses(state)):
            return False
        self.backend.hold(tool, state)
        above = g.pick.copy()
        above[2, 3] += LIFT
        res = self.robot.ik(above, g.q_pre if g.q_pre is not None else self.q_now(), collision_free=True)
        if not res.success or not self.go(res.q):
            return False
        down = g.pick.copy()
        down[2, 3] += PUT_DOWN
        path = self.sim.linear_path(self.robot, None, down, n=25, check_model_collisions=False)
        if path is None:
            return False
        return self._glide(path, LIFT - PUT_DOWN)

    def stroke(self, body: str, target: str, state: State, mode: str) -> bool:
        """Engage the body with the end effector's contact and move the contact along the motion until the
        body is at the target; when a stroke leaves it short (it slid along the contact, or lagged), once more
        from where it is then, up to STROKE_TRIES strokes in all."""
        for attempt in range(STROKE_TRIES):
            if attempt:
                state = self.observed(state)  # the body where the last stroke left it
            if not self._stroke_once(body, target, state, mode):
                return attempt > 0  # a later stroke: the first moved the body, the tree's conditions judge it
            state = self.observed(state)
            if self.backend.object_at_pose(body, target, state):
                return True
        return True

    def _stroke_once(self, body: str, target: str, state: State, mode: str) -> bool:
        """One stroke: the first (`_strokes`) whose line is collision-free in the model (the body out of the
        way: it moves ahead of the contact; a held tool kept off the robot's own links) and whose engage pose
        the arm can approach."""
        start = self.sim.body_pose(body)[:3, 3]
        goal = self.backend.target_pose(body, target, state)[:3, 3]
        up = np.array([0.0, 0.0, 1.0])
        here = self.q_now()
        # the engage frames hold the contact ENGAGE_GAP off the body: it closes that gap before the body moves,
        # so the stroke is that much longer than the body's way (else it stops short: a sampled pose allows
        # 0.01 m); a region is entered a little beyond its centre, or, where the arm's reach ends before that,
        # as far as it reaches while the body still ends well inside the region (SHORTER)
        region = self.backend.world.regions.get(target)
        tried = set()
        for q, C, F, G, G_end, d in self._strokes(body, target, state, mode, start, goal):
            # the engage pose in the arm's present IK branch where it has one (a joint-space path gets there far
            # more easily than into the planner's branch); a stroke already tried is not tried again
            self.backend.place(state)
            near = self.robot.ik(G, here, collision_free=True)
            if near.success and not Collisions(self.robot, here)(near.q):
                q = near.q
            key = (np.round(G, 4).tobytes(), np.round(self.robot.to_angles(q), 3).tobytes(), d.round(4).tobytes())
            if key in tried:
                continue
            tried.add(key)
            extras = [ENGAGE_GAP] if region is None else \
                [ENGAGE_GAP + OVERSHOOT] + [ENGAGE_GAP - b for b in SHORTER if region.contains(goal - d * b)]
            self.backend.place(state, ignore=(body,))
            for extra in extras:
                end = G.copy()  # for the planner's stroke, its checked end (G_end) and the gap closed
                end[:3, 3] += d * max(float((goal - start) @ d) + extra, 0.0)
                if self.sim.linear_path(self.robot, q, end, n=25, collides=Collisions(self.robot, here)) is not None:
                    break
            else:
                continue
            # approach: a push from behind the contact; a pull (a hook behind the body) from above or the side
            side = np.array([-d[1], d[0], 0.0])
            offsets = ([-F[:3, 0], -d + 0.5 * up, up] if mode == PUSH
                       else [up, up - 0.5 * d, side, -side, up + side, up - side])
            if self.approach(G, q, offsets, state):
                break
            if not str(self.sim.last_failure).startswith("no collision-free"):
                return False  # it moved and failed: do not try another way from wherever it is now
        else:
            if not self.sim.last_failure:
                self.sim.last_failure = "no collision-free stroke"
            return False
        self.backend.place(state, ignore=(body,))  # the body moves ahead of the contact
        if not self.line(end, speed=0.06):
            return False
        self._retreat(d, mode)
        self.sim.settle(0.5)
        return True

    def _retreat(self, d: np.ndarray, mode: str) -> bool:
        """Take the contact off the body after a stroke: a push backs off along the stroke; a hook (behind
        the body) is lifted, or first moved back off the body's far side and lifted.  Each by RETREAT, or less
        where the arm's IK has no continuous line that far (the next motion is planned from here: the end
        effector must be clear of the body in the model)."""
        up = np.array([0.0, 0.0, 1.0])
        ways = [-d] if mode == PUSH else [up, up - 0.5 * d, -d]
        here = self.sim.gripper_pose()
        for scale in (1.0, 0.6, 0.3):
            for v in ways:
                back = here.copy()
                back[:3, 3] += RETREAT * scale * v / np.linalg.norm(v)
                path = self.sim.linear_path(self.robot, None, back, n=25, check_model_collisions=False)
                if path is not None:
                    return self._glide(path, RETREAT * scale)
        return False

    def _strokes(self, body: str, target: str, state: State, mode: str, start, goal):
        """Strokes (q, C, F, G, G_end, d) to try, in order: the one the planner checked (`_matched_stroke`),
        the engage it checked, then the end effector's other engage frames on the body for the motion d toward
        the target, then the same frames turned about the vertical through the contact by YAWS (a hook still
        pulls, a flat end still pushes, with the shaft swung aside: room for a long tool beside the robot),
        up to STROKES of them, each with a collision-free configuration in which the held tool is also clear
        of the robot's own links (the planner's reach checks leave that pair out)."""
        robot = self.backend.robot_name

        def along(F):
            d = F[:3, 0].copy()
            d[2] = 0.0
            return d / np.linalg.norm(d)

        matched = self._matched_stroke(body, target, state, mode, start, goal)
        if matched is not None:
            yield matched + (along(matched[2]),)
        u = np.asarray(goal, dtype=float) - np.asarray(start, dtype=float)
        u[2] = 0.0
        if float(np.linalg.norm(u)) < 1e-6:
            return
        u /= np.linalg.norm(u)
        sol = self.backend.reach_solution(body, robot, state, mode)
        if sol is not None and float(along(sol[2]) @ u) >= ALIGNED:  # its motion takes the body the target's way
            q, C, F = sol
            yield q, C, F, F @ np.linalg.inv(C), None, along(F)
        tool = self.backend.held_tool(robot, state)
        self.backend.hold(tool, state, mode)
        contacts = self.backend.end_effector_contacts(robot, state, mode)
        frames = self.backend.engage_frames(body, state, mode, [u])
        tried = 0
        for yaw in (0.0,) + YAWS:
            c, s_ = math.cos(yaw), math.sin(yaw)
            R = np.eye(4)
            R[:2, :2] = [[c, -s_], [s_, c]]
            for C in contacts:
                for F0 in frames:
                    F = F0.copy()
                    F[:3, :3] = R[:3, :3] @ F0[:3, :3]  # about the vertical through the contact point
                    G = F @ np.linalg.inv(C)
                    if tried >= STROKES or not self.robot.can_possibly_reach(G[:3, 3]):
                        continue
                    tried += 1
                    self.backend.place(state)
                    here = self.q_now()
                    res = self.robot.ik(G, here, collision_free=True, starts=self.backend.ik_starts)
                    if res.success and not Collisions(self.robot, here)(res.q):
                        yield res.q, C, F, G, None, u

    def _matched_stroke(self, body: str, target: str, state: State, mode: str, start, goal):
        """The stroke whose end the planner checked (canReachPose: the contact behind the body arrived at the
        target), begun the same way (pitch, roll, height) where the body is now: (q, C, F, G, G_end) or None."""
        end = self.backend.pose_solution(target, self.backend.robot_name, state, mode)
        if end is None or self.backend.arrivals(goal, state, mode)[0][0] != body:
            return None  # none, or not this body's arrival (one already near the target: the point itself)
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
