"""The checked stroke: is there a push or pull of this body to this target, with the end effector as held now, that
the executor can run, and which motions is it?  Answered in the robot model (no simulator), for planner and executor.

    check_stroke(backend, body, target, state, mode, end) -> StrokeMotion | MotionFailure

`end` is an end of the stroke the reach checks found (`pose_solution`: q, contact C in gripper_link, engage frame
F1 with the body arrived at the target).  The stroke begins the same way (pitch, roll, height) where the body is in
`state` and moves along F1's horizontal x, d:

- engage: the gripper at G = F @ C⁻¹, F = F1 moved back along d by the body's way; IK seeded by the end's q,
  collision-free with the body in place;
- stroke: the Cartesian line from the engage to the end, STROKE_WAYPOINTS waypoints (cartesian.py: IK continuity,
  joint limits, a joint-jump bound), the body out of the way (it moves ahead of the contact) and a held tool kept
  off the robot's own links (motions.Collisions); the engage gap ENGAGE_GAP closed before the body moves, and a
  region entered OVERSHOOT beyond its centre, or, where the arm's reach ends before that, up to SHORTER short of it
  while the body still ends INSIDE within the region (never at its edge: a body that slips or lags on the
  contact by a few mm would be left outside) — the first of these ends whose line passes;
- approach: a pre-engage pose APPROACHES away from G along the mode's offsets (a push from behind the contact, a
  pull from above or the side) with a collision-free IK solution and a checked line from it into G, the body in
  place, that ends in the engage configuration, or in another IK branch at G from which the stroke line passes
  (then the engage is that branch: the stroke begins where the approach ends); none: the joint-space path goes
  into the engage configuration itself (as the executor then does);
- transit: the joint-space path from where the arm is when the stroke begins (`transit_start`: the end of the
  grasp's lift with a tool held, the hub with the bare hand) to the first approach candidate it reaches, else to
  the engage configuration itself, in the model with the tool held and the body in place (`check_transit`:
  straight segments, through a carrying pose CARRY above, then the seeded RRT, TRANSIT_LIMITS, for at most
  TRANSIT_TRIES candidates, the farthest off G first); none: the stroke fails as TRANSIT, naming the pairs its
  straight path meets (the executor, in the world the planner predicted, runs this path: affpddl.sim.strokes);
- retreat: the contact taken off the body from the stroke's end (a push backs off, a hook is lifted or moved back
  off the body's far side), RETREAT or 0.6, 0.3 of it, unchecked for collisions (the executor's retreat).

A failure names the motion (ENGAGE, STROKE, TRANSIT; the approach and the retreat have fall-backs and never fail
alone), the
waypoint and what it met (the colliding pair, the IK error).  Configurations are robot-model q vectors; `angles`
the arm's joint values in the model's order.  The executor runs a StrokeMotion's waypoints as they are
(affpddl.sim.strokes).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import math

import numpy as np

from .cartesian import Line, LineFailure, cartesian_line
from .contract import PUSH
from .motions import CARRY, ENGAGE_GAP, TRANSIT_LIMITS, Collisions, Motion, blocked_at, plan

STROKE_WAYPOINTS = 25  # waypoints of every Cartesian line of a stroke (approach, stroke, retreat)
OVERSHOOT = 0.01  # m pushed beyond a region's centre along the stroke
SHORTER = (0.0, 0.02, 0.04)  # m short of a region's centre a stroke may end when the arm reaches no further
INSIDE = 0.015  # m a stroke's end that falls short keeps the body's centre inside the region (slip, lag)
APPROACHES = (0.08, 0.13, 0.18)  # m: pre-engage offsets tried (a tool threaded through a slot needs more)
RETREAT = 0.08  # m the contact is taken off the body after a stroke
RETREAT_SCALES = (1.0, 0.6, 0.3)
STROKES = 300  # engage frames tried beyond the checked ends' strokes when those cannot be carried out
YAWS = tuple(math.radians(a) for a in (20.0, -20.0, 35.0, -35.0))  # turns of an engage frame tried after it

ENGAGE, STROKE, APPROACH, RETREAT_MOTION = "engage", "stroke", "approach", "retreat"
TRANSIT = "transit to the approach pose"
UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class MotionFailure:
    """A motion the model found infeasible: which (`motion`: engage, stroke, approach, retreat; for a grasp
    pre-grasp, grasp line, lift), of what (`what`: e.g. "push of can to region"), why (`detail`), and where and
    against what: the line's failure record (waypoint, colliding pairs, IK error) when it was a line."""

    motion: str
    what: str
    detail: str
    line: LineFailure | None = None

    def __str__(self) -> str:
        return f"the {self.motion} of the {self.what} failed: {self.detail}"

    def as_dict(self) -> dict:
        out = {"motion": self.motion, "of": self.what, "detail": self.detail}
        if self.line is not None:
            out.update(waypoint=self.line.waypoint, waypoints=self.line.n, kind=self.line.kind,
                       pairs=[list(p) for p in self.line.pairs], ik_error=round(self.line.error, 5))
        return out


PHYSICS = "physics"  # the motion a physics rejection names (affpddl.sim.physcheck, --physics-check)


class PhysicsFailure(MotionFailure):
    """A stroke physics defeated: `detail` says what happened (MotionFailure's fields; `motion` is "physics")."""

    def __str__(self) -> str:
        return f"physics: {self.detail} ({self.what})"

    def as_dict(self) -> dict:
        return {"motion": PHYSICS, "of": self.what, "detail": self.detail, "check": "physics"}


@dataclass(frozen=True)
class StrokeMotion:
    """A checked stroke (module docstring): the engage configuration `q_engage` with the contact C on the engage
    frame F (gripper at G), the approach (`pre`: the pre-engage configuration, `approach` the line from it into G;
    both None: straight into q_engage), the `stroke` line into the end pose `end`, the `retreat` line from there
    (None: none found), the horizontal direction `d`, the bodies' poses (`poses`, the held ones' as the state
    has them) it was checked in, how the tool was held (`held`: T_tool_in_gripper, None: the bare hand), and the
    `transit` into its first configuration (`pre`, else `q_engage`) from `transit_start` (None: no start)."""

    body: str
    target: str
    mode: str
    q_engage: np.ndarray
    C: np.ndarray
    F: np.ndarray
    G: np.ndarray
    pre: np.ndarray | None
    approach: Line | None
    stroke: Line
    end: np.ndarray
    retreat: Line | None
    d: np.ndarray
    poses: dict = field(default_factory=dict, repr=False)
    held: np.ndarray | None = field(default=None, repr=False)  # the held tool in gripper_link (None: bare hand)
    transit: Motion | None = field(default=None, repr=False)  # from the stroke's start (`transit_start`) to pre

    def offsets(self) -> list[np.ndarray]:
        return approach_offsets(self.F, self.d, self.mode)


def approach_offsets(F: np.ndarray, d: np.ndarray, mode: str) -> list[np.ndarray]:
    """Directions of a stroke's pre-engage poses from its engage: a push from behind the contact (or back and above,
    or above); a pull (a hook behind the body) from above, above and back, either side, above either side."""
    side = np.array([-d[1], d[0], 0.0])
    if mode == PUSH:
        return [-F[:3, 0], -d + 0.5 * UP, UP]
    return [UP, UP - 0.5 * d, side, -side, UP + side, UP - side]


def stroke_ends(G: np.ndarray, d: np.ndarray, start, goal, region) -> list[np.ndarray]:
    """The gripper poses a stroke from G may end at, in the order tried (module docstring)."""
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    extras = [ENGAGE_GAP] if region is None else \
        [ENGAGE_GAP + OVERSHOOT] + [ENGAGE_GAP - b for b in SHORTER if region.contains(goal - d * (b + INSIDE))]
    out = []
    for extra in extras:
        end = G.copy()
        end[:3, 3] += d * max(float((goal - start) @ d) + extra, 0.0)
        out.append(end)
    return out


def stroke_line(robot, q: np.ndarray, ends: list[np.ndarray], collides) -> Line:
    """The first end whose line from q passes (cartesian_line, the stroke's spacing); else the first's failure."""
    first = None
    for end in ends:
        line = cartesian_line(robot, q, end, STROKE_WAYPOINTS, collides=collides)
        if line.ok:
            return line
        first = first or line
    return first


def approach_candidates(robot, G: np.ndarray, q: np.ndarray, offsets, collides):
    """The pre-engage candidates (configuration, pose, line into G), in turn: APPROACHES away from G along each
    offset, with a collision-free IK solution seeded by q and a passing line into G (the obstacles as placed)."""
    for distance in APPROACHES:
        for v in offsets:
            pre = G.copy()
            pre[:3, 3] += distance * np.asarray(v, dtype=float) / np.linalg.norm(v)
            res = robot.ik(pre, q, collision_free=True)
            if not res.success:
                continue
            line = cartesian_line(robot, res.q, G, STROKE_WAYPOINTS, collides=collides)
            if line.ok:
                yield res.q, pre, line


SAME_BRANCH = 0.01  # rad: an approach line ending this close (every joint) to the engage configuration ends in it


def engage_approaches(backend, state, body: str, G: np.ndarray, q: np.ndarray, line: Line, offsets, collides,
                      stroke_from):
    """(pre, approach, q, line) of each approach candidate in turn (`approach_candidates`, the body in place) whose
    line into G ends in the engage configuration q (within SAME_BRANCH), or ends in another IK branch at G from
    which the stroke line `stroke_from(angles)` (the body out of the way) passes: then the engage is that
    configuration and the stroke that line, so that the stroke begins where the approach ends (the executor
    runs them back to back: a joint-space jump between them would be unchecked); last (None, None, q, line): no
    approach line (the joint-space transit goes into q itself).  The model is left with the body in place."""
    robot = backend.robot
    start = robot.to_angles(q)
    backend.place(state)
    for q_pre, _, approach in approach_candidates(robot, G, q, offsets, collides):
        arrived = np.asarray(approach.angles[-1], dtype=float)
        gap = (arrived - start + math.pi) % (2 * math.pi) - math.pi
        if float(np.max(np.abs(gap))) <= SAME_BRANCH:
            yield q_pre, approach, q, line
            continue
        backend.place(state, ignore=(body,))
        rebased = stroke_from(arrived)
        backend.place(state)
        if rebased.ok:
            yield q_pre, approach, robot.from_angles(arrived), rebased
    yield None, None, q, line


TRANSIT_TRIES = 1  # approaches given to the RRT when none is joined by straight segments (farthest off G first)


def transit_and_approach(backend, state, origin, G: np.ndarray, options, what: str):
    """(transit, (pre, approach, q, line)): the first of `options` (`engage_approaches`) the arm reaches from
    `origin` by straight segments (`Reach.transit`, check_transit), else by the RRT, tried for at most
    TRANSIT_TRIES of them, the pre-engage poses farthest off G first (in freer space the RRT joins them more
    easily): the executor's order.  The MotionFailure of the last tried when none is reached."""
    tried, failure = [], None
    for option in options:
        goal = option[2] if option[0] is None else option[0]
        found = backend.transit(origin, goal, state, what, rrt=False)
        if not isinstance(found, MotionFailure):
            return found, option
        tried.append((option, goal))
        failure = found
    robot = backend.robot
    far = sorted(tried, key=lambda t: -float(np.linalg.norm(robot.fk(t[1])[:3, 3] - G[:3, 3])))
    for option, goal in far[:TRANSIT_TRIES]:
        found = backend.transit(origin, goal, state, what, rrt=True)
        if not isinstance(found, MotionFailure):
            return found, option
        failure = found
    return failure, None


def retreat_line(robot, q_end: np.ndarray, d: np.ndarray, mode: str) -> Line | None:
    """The contact taken off the body from q_end (module docstring), unchecked for collisions; None: no line."""
    here = robot.fk(q_end)
    ways = [-d] if mode == PUSH else [UP, UP - 0.5 * d, -d]
    for scale in RETREAT_SCALES:
        for v in ways:
            back = here.copy()
            back[:3, 3] += RETREAT * scale * v / np.linalg.norm(v)
            line = cartesian_line(robot, q_end, back, STROKE_WAYPOINTS, check=False)
            if line.ok:
                return line
    return None


def horizontal(F: np.ndarray) -> np.ndarray:
    d = F[:3, 0].copy()
    d[2] = 0.0
    return d / np.linalg.norm(d)


def check_stroke(backend, body: str, target: str, state, mode: str, end, *, start_q=None):
    """The stroke of `body` to `target` in `state` that ends as `end` (q1, C, F1) does: a StrokeMotion, or the
    MotionFailure of its first infeasible motion (module docstring).  `start_q`: the arm's configuration the
    motions start from (the transit's start; the tool-against-robot pairs checked are those apart there); None:
    `transit_start`."""
    q1, C, F1 = end
    start = backend.pose_of(body, state)[:3, 3]
    goal = backend.target_pose(body, target, state)[:3, 3]
    d = horizontal(F1)
    F = F1.copy()
    F[:3, 3] -= d * float((goal - start) @ d)
    return check_engage(backend, body, target, state, mode, q1, C, F, d, start_q=start_q)


def other_engages(backend, body: str, target: str, state, mode: str):
    """(C, F, d) of the strokes tried after those from the checked ends, in turn (the executor's order): the end
    effector's engage frames on the body for the motion d toward the target, then the same frames turned about
    the vertical through the contact by YAWS (a hook still pulls, a flat end still pushes, the shaft swung aside),
    up to STROKES of them within the arm's reach."""
    start = backend.pose_of(body, state)[:3, 3]
    u = backend.target_pose(body, target, state)[:3, 3] - start
    u[2] = 0.0
    if float(np.linalg.norm(u)) < 1e-6:
        return
    u /= np.linalg.norm(u)
    contacts = backend.end_effector_contacts(backend.robot_name, state, mode)
    frames = backend.engage_frames(body, state, mode, [u])
    tried = 0
    for yaw in (0.0,) + YAWS:
        c, s_ = math.cos(yaw), math.sin(yaw)
        R = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
        for C in contacts:
            for F0 in frames:
                F = F0.copy()
                F[:3, :3] = R @ F0[:3, :3]
                if tried >= STROKES or not backend.robot.can_possibly_reach((F @ np.linalg.inv(C))[:3, 3]):
                    continue
                tried += 1
                yield C, F, u


def held_start(backend):
    """Where the arm is when a stroke with the held tool begins, as the executor has it: at the end of the lift
    after the grasp (graspplan.GraspMotion), else at the grasp's configuration."""
    grasp = backend.hand.grasp
    motion = backend.grasp_motion(backend.hand.tool, grasp) if getattr(grasp, "pick", None) is not None else None
    if motion is not None:
        return backend.robot.from_angles(motion.lift.angles[-1])
    return getattr(grasp, "q", None)


def transit_start(backend):
    """Where the arm is when a stroke's transit to its approach pose begins, in the planner's checks and in the
    executor alike (which goes back there first when it stands elsewhere): with a held tool the end of the lift
    after its grasp (`held_start`), with the bare hand the hub (motions.hub, where the arm rests).  None: neither."""
    if backend.hand.grasp is not None:
        return held_start(backend)
    return backend.hub()


def _above(robot, q: np.ndarray, height: float | None = None) -> np.ndarray | None:
    """A collision-free configuration (IK seeded by q) with the gripper as at q but CARRY higher (or at `height`)."""
    pose = robot.fk(q)
    pose[2, 3] = pose[2, 3] + CARRY if height is None else max(float(height), float(pose[2, 3]))
    res = robot.ik(pose, q, collision_free=True)
    return res.q if res.success else None


def _through(robot, qs) -> Motion | None:
    """Straight joint-space segments through the configurations qs in turn (None: one is missing or blocked)."""
    motion = None
    for a, b in zip(qs, qs[1:]):
        step = None if a is None or b is None else plan(robot, a, b, iterations=0)
        if step is None:
            return None
        motion = step if motion is None else motion.then(step)
    return motion


def check_transit(robot, start: np.ndarray, goal: np.ndarray, what: str, rrt: bool) -> Motion | MotionFailure:
    """The joint-space path from a stroke's start (`transit_start`) to `goal` (a pre-engage configuration, or the
    engage itself) as the executor moves, in the robot model as placed, the hand holding what it holds (a held tool
    also kept off the robot's own links): unless `rrt`, a straight segment, or two through a carrying pose CARRY
    above the goal (IK seeded by it), or three with the start first raised to that height; with `rrt`,
    RRT-Connect (motions.plan, TRANSIT_LIMITS: seeded, the same path each time).  A MotionFailure(TRANSIT) names
    the colliding pairs of the configuration that collides, or of the first one the straight path meets."""
    collides = Collisions(robot, start)
    for q, which in ((start, "start"), (goal, "approach")):
        if collides(q):
            pairs = ", ".join(f"{a}–{b}" for a, b in collides.pairs(q)[:3])
            return MotionFailure(TRANSIT, what, f"the {which} configuration collides ({pairs})")
    if rrt:
        motion = plan(robot, start, goal, **TRANSIT_LIMITS)
    else:
        motion = plan(robot, start, goal, iterations=0) or _through(robot, [start, _above(robot, goal), goal]) or \
            _through(robot, [start, _above(robot, start, robot.fk(goal)[2, 3] + CARRY), _above(robot, goal), goal])
    if motion is not None:
        return motion
    pairs = ", ".join(f"{a}–{b}" for a, b in blocked_at(robot, start, goal, collides)[:3]) or "nothing"
    how = f"in {TRANSIT_LIMITS['iterations']} RRT-Connect iterations" if rrt else \
        f"as straight segments (direct, or through a pose {CARRY} m above)"
    return MotionFailure(TRANSIT, what, f"no collision-free path from the stroke's start found {how}; the "
                                        f"straight path meets {pairs}")


def check_engage(backend, body: str, target: str, state, mode: str, q_seed, C, F, d, *, start_q=None,
                 starts: int | None = None):
    """The stroke engaging the body with contact C on frame F (the body where `state` has it) and moving along
    d: a StrokeMotion or the MotionFailure of its first infeasible motion.  `q_seed` seeds the engage's IK (None:
    the IK's own starts), with `starts` starts (None: the IK's default when seeded)."""
    robot = backend.robot
    what = f"{mode} of {body} to {target}"
    start = backend.pose_of(body, state)[:3, 3]
    goal = backend.target_pose(body, target, state)[:3, 3]
    G = F @ np.linalg.inv(C)
    origin = transit_start(backend) if start_q is None else start_q  # before placing: the hub places its own scene
    backend.place(state)
    if starts is not None:
        res = robot.ik(G, q_seed, collision_free=True, starts=starts)
    elif q_seed is not None:
        res = robot.ik(G, q_seed, collision_free=True)
    else:
        res = robot.ik(G, collision_free=True, starts=backend.ik_starts)
    if not res.success:
        return MotionFailure(ENGAGE, what, f"no collision-free configuration at the engage pose ({res.reason}, "
                                           f"error {res.error:.4f} m)")
    q = res.q
    start_q = q if origin is None else origin
    collides = Collisions(robot, start_q)  # the body in place
    if collides(q):
        return MotionFailure(ENGAGE, what, f"the engage configuration collides: {collides.pairs(q)[:3]}")
    backend.place(state, ignore=(body,))
    ends = stroke_ends(G, d, start, goal, backend.world.regions.get(target))
    line = stroke_line(robot, q, ends, Collisions(robot, start_q))
    if not line.ok:
        return MotionFailure(STROKE, what, str(line.failure), line.failure)
    options = engage_approaches(backend, state, body, G, q, line, approach_offsets(F, d, mode), collides,
                                lambda a: stroke_line(robot, a, ends, Collisions(robot, start_q)))
    transit = None
    if origin is None:  # no start to check a transit from: the first approach
        pre, approach, q, line = next(options)
    else:  # the arm's way from the stroke's start to an approach, else to the engage itself
        transit, option = transit_and_approach(backend, state, origin, G, options, what)
        if option is None:
            return transit
        pre, approach, q, line = option
    q_end = robot.from_angles(line.angles[-1])
    retreat = retreat_line(robot, q_end, d, mode)
    poses = {b: backend.pose_of(b, state).copy() for b in backend.world.bodies if not backend.is_held(b, state)}
    grasp = backend.hand.grasp
    held = None if grasp is None else np.asarray(grasp.T_tool_in_gripper, dtype=float).copy()
    return StrokeMotion(body, target, mode, q, C, F, G, pre, approach, line, line.end_pose, retreat, d, poses, held,
                        transit)


SAME_POSITION = 0.002  # m: a body observed this close to where a stroke was checked is where it was checked
SAME_ANGLE = math.radians(1.0)


def checked_in(motion: StrokeMotion, poses: dict, held) -> bool:
    """The stroke was checked in this world: every body it saw within SAME_POSITION and SAME_ANGLE of `poses`
    (the same bodies free), the tool held the same way to the same tolerance (`held`: T_tool_in_gripper, None: the
    bare hand)."""
    if set(motion.poses) != set(poses) or (motion.held is None) != (held is None):
        return False
    if held is not None and not near(motion.held, np.asarray(held, dtype=float)):
        return False
    return all(near(T, poses[b]) for b, T in motion.poses.items())


def near(T: np.ndarray, U: np.ndarray) -> bool:
    """Two poses within SAME_POSITION and SAME_ANGLE of each other."""
    c = (np.trace(T[:3, :3].T @ U[:3, :3]) - 1.0) / 2.0
    return float(np.linalg.norm(T[:3, 3] - U[:3, 3])) <= SAME_POSITION and \
        math.acos(max(-1.0, min(1.0, c))) <= SAME_ANGLE
