"""One trial of an evaluation: plan a cell's problem, simulate the plan or force the rejected tool, classify.

`run_trial(spec)` takes a `TrialSpec` (plain data: it crosses process boundaries) and returns the trial's
JSON record (docs/evaluate.md lists its fields).  The taxonomies are fixed:

planner verdict: accepted | rejected | limit | error, with a reason when not accepted:
    shape:no-hook, shape:no-flat-end, shape:too-wide (the gap), shape:too-short, shape:too-wide-and-short,
    shape:not-rigid, shape:other, grasp:too-thick, grasp:none-reachable, reach:object, reach:pose,
    path:no-straight-line, search:limit, input:<message> (error), other:<evaluator>
simulation outcome: success, or the first that applies: tipped (the can's axis more than 45° off the
    vertical at the end); for the last action that could not be carried out, its last motion event:
    blocked (touching which obstacles or bodies), no-ik (at waypoint i of a line), line-rejected (a line
    checked in the model collides or jumps at waypoint i), or no-path (it found no collision-free approach or
    path, and did not move); escaped (every action ran, the plan pulls, the tool touched the can and left it
    short); missed (every action ran, the can ended d metres from its region; for a pick, not held).
    `replan_failed` says whether re-planning from the observed state found no plan, `replan_limit` whether
    a re-plan reached its time limit (the run ends there, a failure like any other).
forced run (a rejection, nominal start only): the rejected tool planned with the criteria that rejected it
    relaxed and its collisions ignored in the model, then run in physics (collisions on): success / the
    simulation outcome above, or untried with why (no use of the needed kind, no reachable grasp, no plan).
"""

from __future__ import annotations

import math
import os
import resource
import time
from dataclasses import dataclass

import numpy as np

from affpddl import exitcodes


@dataclass(frozen=True)
class TrialSpec:
    trial: str  # "<cell id>/<k>"
    cell: str
    k: int  # 0: the nominal start; 1..K: perturbed starts
    domain: str
    problem: str
    can: str
    tool: str
    region: str | None  # the goal region; None: the goal is to hold the can
    modes: tuple[str, ...]
    timeout: float
    replans: int
    forced: bool
    meta: tuple[tuple[str, object], ...] = ()  # copied into the record (template, family, parameters, hashes)
    cache_dir: str | None = None  # where the workers share the tools' shape analyses (OUT/cache)
    physics_check: bool = False  # plan with --physics-check (affpddl.sim.physcheck); forced runs never


def _reset_peak() -> None:
    try:  # Linux: "5" resets the process's peak resident set size (VmHWM)
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass


def _peak_mb() -> float:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return round(int(line.split()[1]) / 1024.0, 1)
    except OSError:
        pass
    return round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1)


def rejection_reason(judgements: dict[str, str], modes, evaluator: str) -> str:
    """The rejection's code: the first stroke the task needs whose tool judgement is not ok, else the
    condition the search could not achieve."""
    for mode in modes:
        code = judgements.get(mode)
        if code not in (None, "ok"):
            return code
    return {"can-reach-object": "reach:object", "can-reach-pose": "reach:pose",
            "straight-line-exists": "path:no-straight-line", "straight-line-poses": "path:no-straight-line"
            }.get(evaluator, f"other:{evaluator or 'unknown'}")


def sim_outcome(spec: TrialSpec, planned, outcome, events, failed, watch, can_pose) -> dict:
    """The simulation's outcome in the fixed taxonomy (module docstring), with its measurements."""
    from affpddl.evaluate import internals as ix

    final_tilt = ix.tilt(can_pose)
    out = {"success": bool(outcome.success), "failure": None, "tilt_deg": round(math.degrees(final_tilt), 1),
           "max_tilt_deg": round(math.degrees(watch["max_tilt"]), 1), "touched": watch["touched"],
           "distance": None, "runs": len(outcome.runs), "events": events[-5:], "failed_actions": failed[-3:],
           "replan_failed": outcome.reason.startswith("re-planning found no plan"),
           "replan_limit": bool(outcome.limit),
           "detail": outcome.reason}  # the executor's own words, for a person; nothing is read from them
    if spec.region is not None:
        c, h = ix.region_box(planned, spec.region)
        gap = np.maximum(0.0, np.abs(can_pose[:2, 3] - c[:2]) - h[:2])
        out["distance"] = round(float(np.linalg.norm(gap)), 4)
    if outcome.success:
        return out
    plan_pulls = any(n == "pull" for run in outcome.runs for n, _ in run.plan)
    if final_tilt > ix.TIPPED:
        out["failure"] = "tipped"
    elif failed and failed[-1]["events"]:
        ev = failed[-1]["events"][-1]
        out["failure"] = ev["kind"]
        if ev["kind"] == "blocked":
            out["blocked_by"] = ev["by"]
        else:
            out["waypoint"] = ev["waypoint"]
    elif failed:
        out["failure"] = "no-path"
    elif plan_pulls and watch["touched"]:
        out["failure"] = "escaped"
    else:
        out["failure"] = "missed"
    return out


def _simulate(spec: TrialSpec, planned, times: dict, key: str) -> dict:
    from affpddl.evaluate import internals as ix

    t0 = time.perf_counter()
    outcome, events, failed, watch, can_pose = ix.simulate(planned, spec.problem, replans=spec.replans,
                                                           timeout=spec.timeout, can=spec.can, tool=spec.tool)
    times[key] = time.perf_counter() - t0
    return sim_outcome(spec, planned, outcome, events, failed, watch, can_pose)


RELAX = {"shape:too-wide": (True, False), "shape:too-short": (False, True),
         "shape:too-wide-and-short": (True, True)}
UNTRIED = {"shape:no-hook": "no use of the needed kind (no hook)",
           "shape:no-flat-end": "no use of the needed kind (no flat end)",
           "shape:not-rigid": "not rigid", "shape:other": "no use the judge knows",
           "grasp:too-thick": "the gripper does not close on it", "grasp:none-reachable": "no reachable grasp"}


def _forced(spec: TrialSpec, reason: str, times: dict) -> dict:
    from affpddl.evaluate import internals as ix

    if reason in UNTRIED or reason.startswith(("search:", "input:")):
        return {"tried": False, "why": UNTRIED.get(reason, reason)}
    width, length = RELAX.get(reason, (False, False))
    t0 = time.perf_counter()
    planned = ix.plan(spec.domain, spec.problem, timeout=spec.timeout, backend_class=ix.forced_backend(width, length))
    times["forced_plan"] = time.perf_counter() - t0
    relaxed = [n for n, on in (("width", width), ("length", length)) if on] + ["tool collisions"]
    if planned.result is None or not planned.result.found:
        why = planned.limit or (planned.result.reason if planned.result is not None else "")
        return {"tried": False, "relaxed": relaxed, "why": f"no plan when forced: {why}"}
    sim = _simulate(spec, planned, times, "forced_simulate")
    return {"tried": True, "relaxed": relaxed, "chosen": ix.chosen(planned), **sim}


def run_trial(spec: TrialSpec) -> dict:
    """Plan, then simulate (accepted) or force (rejected, k = 0) — the trial's record (module docstring)."""
    from affpddl.diagnostics import DiagnosticError
    from affpddl.evaluate import internals as ix

    _reset_peak()
    if spec.cache_dir:
        ix.use_shape_cache(spec.cache_dir)
    record = {"trial": spec.trial, "cell": spec.cell, "k": spec.k, **dict(spec.meta), "status": "done",
              "verdict": None, "reason": None, "judgements": {}, "chosen": None, "sim": None, "forced": None}
    times: dict[str, float] = {}
    t_start = time.perf_counter()
    try:
        planned = ix.plan(spec.domain, spec.problem, timeout=spec.timeout, physics_check=spec.physics_check)
    except DiagnosticError as exc:
        record.update(verdict="error", reason=f"input: {exc.diagnostics[0].headline()}", exit_code=exitcodes.BAD_INPUT)
        return _finish(record, times, t_start)
    times.update(planned.times)
    if planned.result is None:
        record.update(verdict="limit", reason="search:limit", limit=planned.limit, exit_code=exitcodes.LIMIT)
        return _finish(record, times, t_start)
    state = ix.initial_state(planned)
    t0 = time.perf_counter()
    record["judgements"] = ix.judge_tool(planned.backend, spec.tool, state)
    times["judge"] = time.perf_counter() - t0
    if planned.result.found:
        record["verdict"] = "accepted"
        record["chosen"] = ix.chosen(planned)
        record["plan"] = [" ".join((n, *a)) for n, a in planned.result.plan]
        record["sim"] = _simulate(spec, planned, times, "simulate")
        record["exit_code"] = exitcodes.OK if record["sim"]["success"] else exitcodes.NO_PLAN
    else:
        failing = "" if any(record["judgements"].get(m_) not in (None, "ok") for m_ in spec.modes) else \
            ix.stroke_failure(planned, spec.tool, spec.can, spec.region, spec.modes[0])
        reason = rejection_reason(record["judgements"], spec.modes, failing)
        record.update(verdict="rejected", reason=reason, planner_reason=planned.result.reason,
                      exit_code=exitcodes.NO_PLAN)
        if spec.forced and spec.k == 0:
            record["forced"] = _forced(spec, reason, times)
    return _finish(record, times, t_start)


def _finish(record: dict, times: dict, t_start: float) -> dict:
    times["total"] = time.perf_counter() - t_start
    record["times"] = {k: round(v, 3) for k, v in times.items()}
    record["peak_rss_mb"] = _peak_mb()
    record["worker"] = os.getpid()
    return record
