"""The executor's stroke leaves: a push or a pull of a body to a target, with a tool or the bare hand.

A stroke engages the body with the end effector's contact and moves the contact along the motion until the body
is at the target.  First the stroke the planner checked (`GeometricBackend.stroke_motion`, affpddl.semattach.
strokeplan: the same waypoints when the observed world is the one it was checked in, else the same function's
answer for the observed world): its transit from where the stroke begins (strokeplan.transit_start: the end of the
grasp's lift, or the hub; the arm first goes back there when it stands elsewhere), its approach, its stroke line
and its retreat, run as they are (each recorded in the executor's `ran`).  When that stroke cannot be approached from where the arm is, the strokes tried, in order:
the one the planner checked (its end, begun where the body is now), the engage it checked, the end effector's
other engage frames on the body for the same motion (strokeplan.other_engages: turned about the vertical by YAWS,
the shaft swung aside, up to STROKES); each must be collision-free in the model with a held tool also clear of the
robot's own links, its stroke line must pass (strokeplan.stroke_line: the engage gap closed before the body moves,
a region entered OVERSHOOT beyond its centre or up to SHORTER short of it, INSIDE within it, where the arm's
reach ends) and its engage pose must be approachable.  A stroke that leaves the body short is followed by another from where it is
then, up to STROKE_TRIES.  After a stroke the contact is taken off the body (a push backs off, a hook is lifted).

`Stroking` is a mixin of `Executor` (affpddl.sim.execute); it uses `Taking`'s moves (affpddl.sim.taking).
"""

from __future__ import annotations

import math

import numpy as np

from affpddl.model.state import State
from affpddl.semattach.motions import Collisions, execute
from affpddl.semattach.reach import ALIGNED
from affpddl.semattach.contract import PUSH
from affpddl.semattach.strokeplan import (RETREAT, STROKE_WAYPOINTS, TRANSIT, StrokeMotion, approach_offsets,
                                          other_engages, stroke_ends, stroke_line)
from affpddl.sim.taking import AT_START

STROKE_TRIES = 2  # strokes of one push or pull action, each from where the last left the body


class Stroking:
    """The push and pull leaves (module docstring)."""

    def stroke(self, body: str, target: str, state: State, mode: str) -> bool:
        """Engage the body with the end effector's contact and move the contact along the motion until the
        body is at the target; when a stroke leaves it short (it slid along the contact, or lagged), once more
        from where it is then, up to STROKE_TRIES strokes in all.  False (the action's FAILURE: the tree's
        next alternative, or a re-plan) when a stroke cannot be carried out or the body ends short of the
        target or aside: a stroke that leaves it outside is never a success."""
        for attempt in range(STROKE_TRIES):
            if attempt:
                state = self.observed(state)  # the body where the last stroke left it
            if not self._stroke_once(body, target, state, mode):
                return False
            state = self.observed(state)
            if self.backend.object_at_pose(body, target, state):
                return True
        self.sim.last_failure = f"{body} ended outside {target} after {STROKE_TRIES} strokes"
        return False

    def _stroke_once(self, body: str, target: str, state: State, mode: str) -> bool:
        """One stroke: the first (`_strokes`) whose line is collision-free in the model (the body out of the
        way: it moves ahead of the contact; a held tool kept off the robot's own links) and whose engage pose
        the arm can approach."""
        start = self.sim.body_pose(body)[:3, 3]
        goal = self.backend.target_pose(body, target, state)[:3, 3]
        here = self.q_now()
        # the engage frames hold the contact ENGAGE_GAP off the body: it closes that gap before the body moves,
        # so the stroke is that much longer than the body's way (else it stops short: a sampled pose allows
        # 0.01 m); a region is entered a little beyond its centre, or, where the arm's reach ends before that,
        # as far as it reaches while the body still ends INSIDE within the region (SHORTER)
        region = self.backend.world.regions.get(target)
        planned = self.backend.stroke_motion(body, target, state, mode)
        if planned is not None:
            ran = self._run_planned(planned, state)
            if ran is not None:
                return ran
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
            self.backend.place(state, ignore=(body,))
            line = stroke_line(self.robot, q, stroke_ends(G, d, start, goal, region), Collisions(self.robot, here))
            if not line.ok:
                continue
            end = line.end_pose
            # approach: a push from behind the contact; a pull (a hook behind the body) from above or the side
            if self.approach(G, q, approach_offsets(F, d, mode), state):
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

    def _run_planned(self, motion: StrokeMotion, state: State) -> bool | None:
        """Run the checked stroke as it is: a joint-space path to its pre-engage configuration and its line into
        the engage (or a path into the engage itself), the stroke line, the retreat line (the one computed from
        where the arm is when it stopped elsewhere).  None: its approach cannot be reached from here (nothing
        moved; the executor tries its other strokes); else whether it was carried out.  Every line run is recorded
        in `ran` as (motion, model angles)."""
        arrived = self._run_transit(motion, state)
        if arrived is False:
            return False
        if arrived is None:  # no way back to the transit's start from here: an approach planned from here
            candidates = [] if motion.pre is None else \
                [(motion.pre, self.robot.fk(motion.pre), self.sim.to_sim_angles(self.robot, motion.approach.angles))]
            candidates.append((motion.q_engage, motion.G, None))
            if not self._approach_through(candidates, motion.G, state):
                if str(self.sim.last_failure).startswith("no collision-free"):
                    return None
                return False
        if motion.approach is not None:
            self.ran.append(("approach", motion.approach.angles))
        self.backend.place(state, ignore=(motion.body,))  # the body moves ahead of the contact
        path = self.sim.to_sim_angles(self.robot, motion.stroke.angles)
        length = float(np.linalg.norm(motion.end[:3, 3] - motion.G[:3, 3]))
        steps = max(1, math.ceil(length / STROKE_WAYPOINTS / 0.06 / self.sim.time_step))
        waypoints = path[1:]
        if float(np.max(np.abs(self.sim.arm_angles() - path[0]))) > 1e-3:
            waypoints = [path[0]] + waypoints
        self.ran.append(("stroke", motion.stroke.angles))
        if not self.sim.move_arm(waypoints, steps, smooth=False):
            return False
        at_end = float(np.max(np.abs(self.sim.arm_angles() - path[-1]))) < 0.01
        if motion.retreat is not None and at_end:
            self.ran.append(("retreat", motion.retreat.angles))
            self._glide(self.sim.to_sim_angles(self.robot, motion.retreat.angles),
                        float(np.linalg.norm(self.robot.fk(self.robot.from_angles(motion.retreat.angles[-1]))[:3, 3]
                                             - motion.end[:3, 3])))
        else:
            self._retreat(motion.d, motion.mode)
        self.sim.settle(0.5)
        return True

    def _run_transit(self, motion: StrokeMotion, state: State) -> bool | None:
        """The stroke's checked transit (`StrokeMotion.transit`, strokeplan.check_transit) to its first configuration
        and, with a pre-engage, its approach line into the engage: from the transit's start (where the arm is after
        the grasp's lift, or the hub), first back there along a collision-free path when the arm stands elsewhere
        (after another stroke).  None: no transit, or no way back to its start (nothing moved); else whether the
        arm got to the engage.  The transit run is recorded in `ran` as (TRANSIT, model angles)."""
        path = motion.transit
        if path is None:
            return None
        self.backend.place(state)
        if float(np.max(np.abs(self.q_now_angles() - self.robot.to_angles(path.start)))) > AT_START:
            back = self._path_from_here(path.start)
            if back is None:
                return None
            path = back.then(path)
        self.ran.append((TRANSIT, [self.robot.to_angles(q) for q in path.path]))
        if not execute(path, self.sim, self.angles):
            return False
        if motion.approach is None:
            return True
        return self._glide(self.sim.to_sim_angles(self.robot, motion.approach.angles),
                           float(np.linalg.norm(motion.G[:3, 3] - self.robot.fk(motion.pre)[:3, 3])))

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
        self.backend.hold(self.backend.held_tool(robot, state), state, mode)
        for C, F, d in other_engages(self.backend, body, target, state, mode):
            G = F @ np.linalg.inv(C)
            self.backend.place(state)
            here = self.q_now()
            res = self.robot.ik(G, here, collision_free=True, starts=self.backend.ik_starts)
            if res.success and not Collisions(self.robot, here)(res.q):
                yield res.q, C, F, G, None, d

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
