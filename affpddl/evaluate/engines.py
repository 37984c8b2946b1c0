"""Where trials run: local worker processes (the default) or Ray tasks.

Both engines take `TrialSpec`s and call `on_record(record)` in the calling process once per trial, in the
order trials finish.  A trial is never lost with another: one that raises is recorded with status
"crashed" (the error's type and message, exit code 70); one whose worker dies (a segfault, a kill) is
"crashed" with the signal or exit code; one that runs past the deadline is stopped and recorded "timeout"
(exit code 3).  Ctrl-C stops the workers and raises KeyboardInterrupt after the last complete record: what
was recorded stays, what ran is run again by `--resume`.

`LocalEngine(jobs)`: `jobs` worker processes (spawned, so no state is shared with the caller), each running
one trial at a time and kept across trials, so its imports, the parsed robot model and the shape analyses
(memoised by geometry) stay warm.  A worker past the deadline is killed and replaced.

`RayEngine(address, jobs)`: each trial a Ray task (`ray.remote(max_retries=0)`), at most `jobs` in flight;
Ray keeps its worker processes, and so their caches, across tasks.  Ray has no per-call timeout: the
deadline is `ray.wait(..., timeout=...)` and `ray.cancel(ref, force=True)`, which ends the worker.
`address` None starts a local Ray with `jobs` CPUs; otherwise it joins that cluster ("auto": the running one).
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import signal
import time
import traceback
from multiprocessing.connection import wait
from typing import Callable, Iterable

from affpddl import exitcodes
from affpddl.evaluate.trial import TrialSpec, run_trial

OnRecord = Callable[[dict], None]


def failed_record(spec: TrialSpec, status: str, detail: str, elapsed: float) -> dict:
    """The record of a trial that did not finish: crashed or timeout."""
    code = exitcodes.LIMIT if status == "timeout" else exitcodes.INTERNAL
    return {"trial": spec.trial, "cell": spec.cell, "k": spec.k, **dict(spec.meta), "status": status,
            "verdict": None, "reason": None, "detail": detail, "judgements": {}, "chosen": None, "sim": None,
            "forced": None, "exit_code": code, "times": {"total": round(elapsed, 3)}, "peak_rss_mb": None}


def safe_trial(spec: TrialSpec) -> dict:
    """run_trial, with an exception inside it turned into a "crashed" record."""
    t0 = time.perf_counter()
    try:
        return run_trial(spec)
    except Exception as exc:  # a bug in affpddl on this cell: recorded, the others go on
        last = traceback.extract_tb(exc.__traceback__)[-1]
        detail = f"{type(exc).__name__}: {exc} ({os.path.basename(last.filename)}:{last.lineno})"
        return failed_record(spec, "crashed", detail, time.perf_counter() - t0)


def _worker(conn) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    while True:
        try:
            spec = conn.recv()
        except EOFError:
            return
        if spec is None:
            return
        conn.send(safe_trial(spec))


class LocalEngine:
    def __init__(self, jobs: int) -> None:
        self.jobs = max(1, int(jobs))
        self.ctx = mp.get_context("spawn")

    def _start(self):
        parent, child = self.ctx.Pipe()
        proc = self.ctx.Process(target=_worker, args=(child,), daemon=True)
        proc.start()
        child.close()
        return proc, parent

    def run(self, specs: Iterable[TrialSpec], deadline: float, on_record: OnRecord) -> None:
        queue = list(specs)
        queue.reverse()
        workers = [self._start() for _ in range(min(self.jobs, len(queue)))]
        busy: dict[int, tuple[TrialSpec, float]] = {}  # worker index -> (spec, start)
        try:
            while queue or busy:
                for i, (proc, conn) in enumerate(workers):
                    if i not in busy and queue:
                        spec = queue.pop()
                        try:
                            conn.send(spec)
                        except OSError:  # the worker died before it was handed the trial: recorded below
                            pass
                        busy[i] = (spec, time.monotonic())
                now = time.monotonic()
                nearest = min(start + deadline for _, start in busy.values()) - now
                ready = wait([w[1] for i, w in enumerate(workers) if i in busy] +
                             [w[0].sentinel for i, w in enumerate(workers) if i in busy], timeout=max(0.0, nearest))
                now = time.monotonic()
                for i in list(busy):
                    proc, conn = workers[i]
                    spec, start = busy[i]
                    if conn in ready or conn.poll():
                        try:
                            record = conn.recv()
                        except (EOFError, OSError):
                            record = None
                        if record is not None:
                            del busy[i]
                            on_record(record)
                            continue
                    if proc.sentinel in ready or not proc.is_alive():
                        proc.join(1)
                        code = proc.exitcode
                        how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"
                        on_record(failed_record(spec, "crashed", f"the worker process died ({how})", now - start))
                    elif now - start >= deadline:
                        proc.kill()
                        proc.join(5)
                        on_record(failed_record(spec, "timeout", f"stopped after the {deadline:g} s deadline",
                                                now - start))
                    else:
                        continue
                    del busy[i]
                    workers[i] = self._start()
        finally:
            for proc, conn in workers:
                if proc.is_alive() and not busy:
                    try:
                        conn.send(None)
                    except OSError:
                        pass
                    proc.join(2)
                if proc.is_alive():
                    proc.kill()
                    proc.join(2)


class RayEngine:
    def __init__(self, address: str | None, jobs: int) -> None:
        import ray  # the optional extra: pip install 'affpddl[ray]'

        self.ray = ray
        self.jobs = max(1, int(jobs))
        if not ray.is_initialized():
            quiet = {"log_to_driver": False, "logging_level": logging.ERROR}  # nothing but errors on stderr
            if address is None:
                ray.init(num_cpus=self.jobs, include_dashboard=False, **quiet)
            else:
                ray.init(address=address, **quiet)
        self.remote = ray.remote(max_retries=0)(safe_trial)

    def run(self, specs: Iterable[TrialSpec], deadline: float, on_record: OnRecord) -> None:
        ray = self.ray
        queue = list(specs)
        queue.reverse()
        flying: dict = {}  # ref -> (spec, start)
        try:
            while queue or flying:
                while queue and len(flying) < self.jobs:
                    spec = queue.pop()
                    flying[self.remote.remote(spec)] = (spec, time.monotonic())
                now = time.monotonic()
                nearest = min(start + deadline for _, start in flying.values()) - now
                done, _ = ray.wait(list(flying), num_returns=1, timeout=max(0.0, nearest))
                now = time.monotonic()
                for ref in done:
                    spec, start = flying.pop(ref)
                    try:
                        on_record(ray.get(ref))
                    except Exception as exc:  # the task's worker died (RayTaskError, WorkerCrashedError, ...)
                        on_record(failed_record(spec, "crashed", f"{type(exc).__name__}: {str(exc)[:300]}",
                                                now - start))
                for ref, (spec, start) in list(flying.items()):
                    if now - start >= deadline:
                        ray.cancel(ref, force=True)
                        del flying[ref]
                        on_record(failed_record(spec, "timeout", f"cancelled after the {deadline:g} s deadline",
                                                now - start))
        finally:
            for ref in flying:
                ray.cancel(ref, force=True)
