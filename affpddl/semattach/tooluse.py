"""The Augment operator on the backend's scene (thesis §5.1): the targets a tool must reach (the thesis's P), the
prototype of each stroke mode (prototype.py), every tool judged against it from its shape (judge.py) and held by a
reachable grasp where it lies (grasps.py): `tool_in_hand`.  `ToolUse` is mixed into `GeometricBackend`
(backend.py), whose scene, state and memo it reads.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math

import numpy as np

from affpddl.model.state import State

from .contract import CONTACT, PULL, PUSH
from .hand import HeldTool
from .motions import PITCHES, frame_along
from .shapes.parts import oriented_extents

PROTOTYPE_PITCHES = (1, 2, 0)  # the order in which the prototype tries them (indices into PITCHES)


class ToolUse:
    """The Augment queries of `GeometricBackend` (a mixin: it reads the backend's world, robot, state and memo)."""

    def describe(self, tool: str):
        """The tool's shape descriptor, from its geometry alone (cached by geometry)."""
        from affpddl.semattach.shapes.predicates import describe_tool

        solid = self.world.solids[tool]
        return describe_tool(solid.mesh)

    def prototype_targets(self, mode: str) -> list[list[np.ndarray]]:
        """The poses the prototype must reach (the thesis's P), one set per pitch (PITCHES): for each of the
        task's bodies (the goal's), its engage frame for its first motion in this mode, and for each region
        the contact behind the body arriving there; both at the body's middle height."""
        sets: list[list[np.ndarray]] = [[] for _ in PITCHES]
        state = self._task_state
        if state is None:
            return []
        key = ("targets", mode)  # fixed by the task state and the base poses (rebase clears the memo)
        if key in self._memo:
            return self._memo[key]
        for k, pitch in enumerate(PITCHES):
            for body in self.focus:
                if self.is_held(body, state):
                    continue
                T = self.pose_of(body, state)
                motions = self.motions(body, state, mode)
                if not motions:
                    continue  # this mode moves the body nowhere the task wants it
                direction = motions[0]
                c = self._middle_contact(body, T, direction)
                x = direction * math.cos(pitch) + np.array([0.0, 0.0, -math.sin(pitch)])
                sets[k].append(frame_along(c, x))
            for name in self.world.regions:
                point = self.pose_point(name)
                arriving, direction = self.arrivals(point, state, mode)[0]
                if arriving is None or (float(direction @ self.radial(point)) > 0) != (mode == PUSH):
                    continue  # no body of the task can arrive there in this mode
                T = self.pose_of(arriving, state).copy()
                T[:2, 3] = point[:2]
                c = self._middle_contact(arriving, T, direction)
                x = direction * math.cos(pitch) + np.array([0.0, 0.0, -math.sin(pitch)])
                sets[k].append(frame_along(c, x))
        self._memo[key] = [ts for ts in sets if ts]
        return self._memo[key]

    def prototype(self, mode: str):
        """The tool prototype for a mode (Algorithm 1): the least added length over the variants."""
        from affpddl.semattach.prototype import prototype

        targets = self.prototype_targets(mode)
        key = self._proto_key(mode, targets)
        if not targets:
            return None
        if key in self._memo:
            return self._memo[key]
        self.hold(None, None)
        best = None
        for k in PROTOTYPE_PITCHES:  # the least demanding variant: a tool needs to fit one way of reaching
            if k >= len(targets):
                continue
            # the added link must clear the environment (obstacles), not the movable bodies (the thesis:
            # "the collision depth between the augmented tool and the environment")
            proto = prototype(self.robot, targets[k], contact=CONTACT[mode], exclude=self._body_pieces())
            if best is None or _proto_rank(proto) > _proto_rank(best):
                best = proto
        self._memo[key] = best
        if best is not None:
            self._note(f"tool prototype for {mode}: " + "; ".join(best.reasons))
        return best

    def _proto_key(self, mode: str, targets=None) -> tuple:
        targets = self.prototype_targets(mode) if targets is None else targets
        known = self._memo.get(("proto-key", mode))  # the key of the memoised targets list, built once
        if known is not None and known[0] is targets:
            return known[1]
        key = ("proto", mode, tuple(tuple(np.round(T, 4).ravel()) for ts in targets for T in ts))
        self._memo[("proto-key", mode)] = (targets, key)
        return key

    def _body_pieces(self) -> tuple[str, ...]:
        return tuple(self.robot.geom.geometryObjects[gid].name for body in self.world.bodies
                     for gid, _ in self._pieces[body])

    def tool_in_hand(self, tool: str, state: State | None) -> HeldTool | None:
        """How the tool is held for each mode (Augment): the prototype of the mode, the tool judged against it
        from its geometry, and every use with a reachable grasp of the tool where it lies, ranked
        (`HeldTool.candidates`); `grasps[mode]` is the candidate the motion checks kept (`keep_candidate`), the
        first before any check, or the one being tried (`trying_candidate`).  None: no mode."""
        if tool in self.pinned and state is not None and self.is_held(tool, state):
            return self.pinned[tool]
        ranked = self._ranked(tool, state)
        if ranked is None:
            return None
        from affpddl.semattach.grasps import tip_frame

        trial = self._trial.get(ranked.key, {})
        pick = {m: trial.get(m, ranked.kept.get(m, 0)) for m in ranked.candidates}
        at = tuple(sorted(pick.items()))
        if at not in ranked.held:
            held = HeldTool(tool, {}, {}, dict(ranked.candidates))  # the lists shared: a grasp held_as adds
            for m, k in pick.items():
                held.grasps[m] = ranked.candidates[m][k]
                held.contacts[m] = [tip_frame(held.grasps[m])]
            ranked.held[at] = held
        return ranked.held[at]

    def _ranked(self, tool: str, state: State | None) -> "_Ranked | None":
        """The tool's candidates for each mode where it lies (memoised; None: no mode has one): for every use
        the judge found, in its order (judge.py), the first reachable grasp of that use."""
        from affpddl.semattach.judge import judge
        from affpddl.semattach.grasps import grasp_poses

        solid = self.world.solids[tool]
        where = self.pose_of(tool, state) if state is not None else self.base_poses[tool]
        key = ("held", tool, tuple(np.round(where, 4).ravel()),
               tuple(self._proto_key(m) for m in (PUSH, PULL)))
        if key in self._memo:
            return self._memo[key]
        ranked = _Ranked(key)
        rigid = {"true": True, "false": False}.get(str(solid.properties.get("rigidity", "")).lower())
        extent = max(oriented_extents(solid.mesh))  # memoised by the mesh's geometry
        for mode in (PUSH, PULL):
            proto = self.prototype(mode)
            if proto is None:
                continue
            # cheap screens before any shape analysis: not rigid, or shorter than the lever the prototype needs
            if rigid is False:
                self._note(f"{tool} for {mode}: rejected: not rigid (given), the prototype is rigid")
                ranked.log.append(_entry(tool, mode, None, "rejected", "not rigid (given), the prototype is rigid"))
                continue
            if extent < proto.lever:
                why = (f"too short: {extent:.3f} m long in all, the prototype needs {proto.lever:.3f} m from a "
                       f"grasp to the contact")
                self._note(f"{tool} for {mode}: rejected: {why}")
                ranked.log.append(_entry(tool, mode, None, "rejected", why))
                continue
            descriptor = self.describe(tool)
            verdict = judge(descriptor, proto, rigid=rigid, mesh=solid.mesh)
            self._note(f"{tool} for {mode}: " + "; ".join(verdict.reasons))
            for why in verdict.rejected:
                use, _, check = why.partition(": ")
                ranked.log.append(_entry(tool, mode, use, "rejected", check or why))
            if not verdict.accepted:
                continue
            ranked.uses_of[mode], ranked.needed[mode] = list(verdict.uses), proto.needed
            self.hold(None, None)
            if state is not None:
                self.place(state, ignore=(tool,))
            found = []
            for use in verdict.uses:
                grasps = grasp_poses(descriptor, solid.mesh, use, where, robot=self.robot,
                                     exclude=tuple(f"{tool}#{k}" for k in range(len(solid.pieces))))
                # the first reachable grasp whose motions (the path from the hub, grasp line, lift) the executor
                # can run (graspplan.py)
                reachable = [g for g in grasps if g.reachable]
                grasp = next((g for g in reachable if self._grasp_runs(tool, g, state)), None)
                label = f"{use.contact} at {_fmt(use.point)}, {use.hold}"
                if grasp is None:
                    why = "no reachable grasp where it lies"
                    if reachable:
                        failure = self.grasp_failure(tool, reachable[0])
                        why += f" whose motions pass ({failure})"
                    ranked.log.append(_entry(tool, mode, label, "rejected", why))
                    continue
                text = (f"grasp at {_fmt(grasp.grasp_point)} ({grasp.approach}), contact {use.contact} at "
                        f"{_fmt(use.point)}, lever {grasp.lever:.3f} m")
                self._note(f"{tool} for {mode}: " + (text if not found else f"candidate {len(found) + 1}: {text}"))
                found.append(grasp)
            if found:
                ranked.candidates[mode] = found
            else:
                self._note(f"{tool} for {mode}: no use has a reachable grasp where it lies")
        # one hold for every mode it serves: the shared grasp first among the other mode's candidates
        first = HeldTool(tool, {m: c[0] for m, c in ranked.candidates.items()}, {})
        self._one_hold(tool, first, ranked.uses_of, ranked.needed)
        for m, g in first.grasps.items():
            if g is not ranked.candidates[m][0]:
                ranked.candidates[m].insert(0, g)
        for m, found in ranked.candidates.items():
            for k, g in enumerate(found):
                entry = _entry(tool, m, f"{g.use.contact} at {_fmt(g.use.point)}, {g.use.hold}", "candidate", "")
                entry.update(rank=k + 1, lever=round(float(g.lever), 4), approach=g.approach,
                             grasp=[round(float(v), 4) for v in g.grasp_point])
                ranked.log.append(entry)
                ranked.entries[(m, k)] = entry
        self._memo[key] = ranked if ranked.candidates else None
        self._reports[key] = ranked
        return self._memo[key]

    def _grasp_runs(self, tool: str, grasp, state: State | None) -> bool:
        """The executor can take the tool by the grasp: its grasp line and lift (`grasp_motion`) and, in a known
        state (not in a relaxed view, which checks no collisions), the path to it from the hub (`grasp_path`);
        the model is left with the hand empty and the tool out of the way."""
        if self.grasp_motion(tool, grasp) is None:
            return False
        return state is None or self.relaxed or self.grasp_path(tool, grasp, state) is not None

    def candidate_order(self, tool: str | None, state: State | None, mode: str) -> list[int | None]:
        """The candidates of the held tool to try for a motion check in this mode, in turn: the one kept first,
        then the others in rank order; [None] when there is nothing to choose (no tool, a pinned hold, one
        candidate)."""
        if tool is None or (tool in self.pinned and state is not None and self.is_held(tool, state)):
            return [None]
        ranked = self._ranked(tool, state)
        if ranked is None or len(ranked.candidates.get(mode, ())) < 2:
            return [None]
        k = ranked.kept.get(mode, 0)
        return [k] + [j for j in range(len(ranked.candidates[mode])) if j != k]

    def held_as(self, tool: str, state: State | None, grasp, mode: str) -> int | None:
        """The tool's candidate for `mode` held by the same physical grasp as `grasp` (its tool-in-gripper
        transform within SAME_HOLD): one already ranked, else the grasp shared with a use of the mode that
        admits it (`_shared_use`, appended to the mode's candidates); None: the tool held so serves no use of
        the mode (a re-grasp would be needed)."""
        ranked = self._ranked(tool, state)
        if ranked is None or mode not in ranked.candidates:
            return None
        found = ranked.candidates[mode]
        for k, g in enumerate(found):
            if same_hold(g, grasp):
                return k
        shared = self._shared_use(grasp, ranked.uses_of.get(mode, []))
        if shared is None:
            return None
        found.append(shared)
        k = len(found) - 1
        entry = _entry(tool, mode, f"{shared.use.contact} at {_fmt(shared.use.point)}, {shared.use.hold}",
                       "candidate", "")
        entry.update(rank=k + 1, lever=round(float(shared.lever), 4), approach=shared.approach,
                     grasp=[round(float(v), 4) for v in shared.grasp_point])
        ranked.log.append(entry)
        ranked.entries[(mode, k)] = entry
        return k

    def episode_checks(self, tool: str | None) -> dict[str, list[tuple]]:
        """The motion checks the held tool passed since it was last seen not held (mode -> [(name, check(k))]):
        while it stays in the hand it is held one way, so a candidate for any mode must also pass these held as
        it is (`held_as`).  The planner's runs tick from a state where it lies (`end_episodes`)."""
        found = self._episodes.get(tool) if tool is not None else None
        return {m: list(c.items()) for m, c in found.items()} if found else {}

    def record_episode(self, tool: str, mode: str, key: tuple, check) -> None:
        """A motion check (`key`: its name and situation; `check(k)`) the kept candidate passed while the tool
        is held."""
        if not self.relaxed:
            self._episodes.setdefault(tool, {}).setdefault(mode, {})[key] = check

    def end_episodes(self, state: State) -> None:
        """Every tool not held in `state` is no longer held as it was: its recorded checks are forgotten (the
        next time it is taken, it may be taken another way)."""
        for tool in [t for t in self._episodes if not self.is_held(t, state)]:
            del self._episodes[tool]

    def candidate_grasp(self, tool: str, state: State | None, mode: str, k: int):
        """The k-th candidate grasp of the tool for the mode."""
        return self._ranked(tool, state).candidates[mode][k]

    def kept_grasp(self, tool: str, state: State | None, mode: str):
        """The grasp kept for the mode (None: the tool has no candidate for it)."""
        ranked = self._ranked(tool, state)
        if ranked is None or mode not in ranked.candidates:
            return None
        return ranked.candidates[mode][ranked.kept.get(mode, 0)]

    def keep_with(self, tool: str, state: State | None, mode: str, k: int) -> None:
        """Keep the k-th candidate for the mode because the tool is held by its grasp for another mode
        (`held_as`): its checks stay (it passed them held so)."""
        ranked = self._ranked(tool, state)
        if ranked is None or self.relaxed:
            return
        before = ranked.kept.get(mode, 0)
        if before != k and ranked.entries[(mode, before)]["verdict"] == "kept":
            ranked.entries[(mode, before)].update(verdict="candidate")
        ranked.entries[(mode, k)].update(verdict="kept", failed="")
        ranked.kept[mode] = k

    def conflict(self, tool: str, state: State | None, mode: str, k: int, failed: list, why: str) -> None:
        """Candidate k passes the mode's own checks but not with the tool held as another mode's kept candidate
        has it (`why`): noted for explain, the candidate's entry "failed" with it; `failed`: (j, name) of the
        candidates tried before it."""
        ranked = self._ranked(tool, state)
        if ranked is None or self.relaxed:
            return
        for j, name in failed:
            if ranked.entries[(mode, j)]["verdict"] != "kept":
                ranked.entries[(mode, j)].update(verdict="failed", failed=f"the {name}")
        if ranked.entries[(mode, k)]["verdict"] != "kept":
            ranked.entries[(mode, k)].update(verdict="failed", failed=why)
        g = ranked.candidates[mode][k]
        self._note(f"{tool} for {mode}: candidate {k + 1} (grasp at {_fmt(g.grasp_point)}, {g.use.hold}) not "
                   f"usable while the tool is held for another use: {why}")

    def checks_of(self, tool: str, state: State | None, mode: str) -> list[tuple]:
        """The motion checks the kept candidate passed for the mode, (name, check(k)), in the order asked."""
        ranked = self._ranked(tool, state)
        return list(ranked.checks.get(mode, ())) if ranked is not None else []

    @contextlib.contextmanager
    def trying_candidate(self, tool: str | None, state: State | None, mode: str, k: int | None):
        """While inside: `tool_in_hand` holds the tool by its k-th candidate for the mode (None: as it is)."""
        ranked = self._ranked(tool, state) if tool is not None and k is not None else None
        if ranked is None:
            yield None
            return
        before = self._trial.get(ranked.key)
        self._trial[ranked.key] = {mode: k}
        try:
            yield k
        finally:
            if before is None:
                self._trial.pop(ranked.key, None)
            else:
                self._trial[ranked.key] = before

    def keep_candidate(self, tool: str, state: State | None, mode: str, k: int, failed: list, check: tuple,
                       *, afresh: bool = False) -> None:
        """The k-th candidate passed a motion check (`check`: (name, check(k))) and every earlier one (afresh:
        it is the first check): the plan uses it for the mode from now on (Augment's pick, the strokes and the
        executor read it from `tool_in_hand`).  `failed`: (j, name) of the candidates tried before it and the
        check each failed.  Relaxed views keep nothing."""
        if self.relaxed:
            return
        ranked = self._ranked(tool, state)
        if ranked is None:
            return
        checks = ranked.checks.setdefault(mode, [])
        if afresh:
            checks.clear()
        if check[0] not in [c[0] for c in checks]:
            checks.append(check)
        for j, name in failed:
            if ranked.entries[(mode, j)]["verdict"] != "kept" or j != k:
                ranked.entries[(mode, j)].update(verdict="failed", failed=f"the {name}")
        before = ranked.kept.get(mode, 0)
        ranked.entries[(mode, k)].update(verdict="kept", failed="")
        ranked.kept[mode] = k
        if k != before:
            g = ranked.candidates[mode][k]
            self._note(f"{tool} for {mode}: candidate {k + 1} kept (grasp at {_fmt(g.grasp_point)}, "
                       f"{g.use.hold}, lever {g.lever:.3f} m): "
                       + "; ".join(f"candidate {j + 1} failed the {name}" for j, name in failed))

    def candidate_report(self) -> list[dict]:
        """Every tool's candidates judged so far, per mode: each use with its verdict ("rejected", "candidate",
        "kept", "failed") and the failed check ("" when none), in the order judged."""
        return [dict(e) for r in self._reports.values() for e in r.log]

    def _one_hold(self, tool: str, held: HeldTool, uses_of: dict[str, list], needed: dict[str, float]) -> None:
        """Hold the tool one way for every mode where that hold serves them all: the grasp of the mode whose
        prototype asks the most of a tool (ties: push) is kept for another mode when one of that mode's uses
        admits it (the same hold and axis, the grasp point inside its grasp segment, a lever long enough):
        the tool is not regrasped between strokes, a different part of it makes the contact (the thesis's
        claw pulls, the back of the same hammer's head pushes)."""
        if len(held.grasps) < 2:
            return
        first = max(held.grasps, key=lambda m: needed.get(m, 0.0))
        g = held.grasps[first]
        for other in [m for m in held.grasps if m != first]:
            shared = self._shared_use(g, uses_of.get(other, []))
            if shared is None:
                continue
            held.grasps[other], held.contacts[other] = shared, [shared.tip_in_gripper]
            use = shared.use
            self._note(f"{tool} for {other}: held as for {first} (grasp at {_fmt(g.grasp_point)}), contact "
                       f"{use.contact} at {_fmt(use.point)}, lever {shared.lever:.3f} m")

    @staticmethod
    def _shared_use(g, uses: list):
        """The grasp `g` (held the same way) used for the first of `uses` that admits it: the same hold and
        axis, the grasp point inside the use's grasp segment, a lever long enough; None: none does."""
        from affpddl.semattach.grasps import tip_frame

        for use in uses:
            ax = np.asarray(use.axis, dtype=float)
            if use.hold != g.hold or float(ax @ np.asarray(g.use.axis, dtype=float)) < 1.0 - 1e-6:
                continue
            t = float(np.asarray(g.grasp_point, dtype=float) @ ax)
            lo, hi = sorted(float(np.asarray(p, dtype=float) @ ax) for p in use.grasp_segment)
            lever = float(np.asarray(use.point, dtype=float) @ ax) - t
            if not lo - 1e-6 <= t <= hi + 1e-6 or lever < use.need - 1e-9:
                continue
            shared = dataclasses.replace(g, use=use, lever=lever, tip_in_gripper=None)
            return dataclasses.replace(shared, tip_in_gripper=tip_frame(shared))
        return None

    def prototypes(self) -> list:
        """The prototypes computed so far (one per stroke mode and set of targets), in the order computed."""
        return [p for k, p in self._memo.items() if isinstance(k, tuple) and k and k[0] == "proto" and p is not None]


@dataclasses.dataclass
class _Ranked:
    """A tool's candidates where it lies (`ToolUse._ranked`): per mode the grasps in rank order, the one kept."""

    key: tuple
    candidates: dict[str, list] = dataclasses.field(default_factory=dict)  # mode -> grasps.Grasp, best first
    kept: dict[str, int] = dataclasses.field(default_factory=dict)  # mode -> the candidate a motion check passed
    uses_of: dict[str, list] = dataclasses.field(default_factory=dict)  # mode -> the judge's uses, best first
    needed: dict[str, float] = dataclasses.field(default_factory=dict)  # mode -> the prototype's added length
    held: dict[tuple, HeldTool] = dataclasses.field(default_factory=dict)  # ((mode, k), ...) -> the HeldTool
    log: list[dict] = dataclasses.field(default_factory=list)  # every use judged, for explain's JSON
    entries: dict[tuple, dict] = dataclasses.field(default_factory=dict)  # (mode, k) -> its entry in log
    checks: dict[str, list] = dataclasses.field(default_factory=dict)  # mode -> (name, check(k)) the kept passed


SAME_HOLD = 1e-6  # m and rad (entries of the tool-in-gripper transform): two grasps this close are one


def same_hold(a, b) -> bool:
    """Two grasps hold the tool the same way: their tool-in-gripper transforms agree within SAME_HOLD."""
    return bool(np.allclose(np.asarray(a.T_tool_in_gripper, dtype=float), np.asarray(b.T_tool_in_gripper, dtype=float),
                            atol=SAME_HOLD))


def _proto_rank(p) -> tuple:
    """How well a prototype variant serves (larger: better): converged end-on first, the least added length
    among those; else one a side hold can serve (a wrist pitched down at a table's height, where a level hand
    collides at every Δl), the shortest side lever among those."""
    if p.converged:
        return (2, -p.needed)
    return (1, -p.side_need) if p.usable else (0, -p.needed)


def _entry(tool: str, mode: str, use: str | None, verdict: str, failed: str) -> dict:
    return {"tool": tool, "mode": mode, "use": use or "", "verdict": verdict, "failed": failed}


def _fmt(p) -> str:
    return "(" + ", ".join(f"{float(v):.3f}" for v in p) + ")"
