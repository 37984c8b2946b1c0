"""`affpddl evaluate`: expand a grid into OUT/, run its trials on an engine, write the report.

OUT/ after a run (docs/evaluate.md):

    grid.toml        the grid file as given          domain.pddl   the domain the problems are planned in
    problems/        every cell's problem, and its perturbed starts (CELL.pK.pddl): each one can be run alone,
                     `affpddl simulate OUT/domain.pddl OUT/problems/CELL.pddl`
    meshes/          copies of a mesh family's files, named by their hash (the problems refer to them)
    cache/           the tools' shape analyses, shared by the workers and by a resumed run (the analysis cache, `affpddl.cache`, pointed there)
    trials.jsonl     one JSON line per finished trial, appended as trials finish
    summary.json, summary.md, heatmap-TEMPLATE.png, times.png   (affpddl.evaluate.report)

Consistency: problems are written before any trial runs (the same bytes on every run of the same grid);
a trial's line is appended whole and flushed when it finishes, so an interruption (Ctrl-C, a killed run)
leaves every line complete but perhaps the last, which the next reading drops; `--resume` keeps the lines
there and runs only the trials they lack.  Without `--resume`, an OUT/ that already holds trials is refused.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from affpddl.diagnostics import Diagnostic, DiagnosticError
from affpddl.evaluate.grid import Cell, Grid, load_grid
from affpddl.evaluate.scenes import names, problem_text
from affpddl.evaluate.trial import TrialSpec


@dataclass
class Prepared:
    grid: Grid
    cells: list[Cell]
    specs: list[TrialSpec]


def read_trials(path: Path) -> list[dict]:
    """The complete records of a trials.jsonl (a torn last line, from an interrupted write, is dropped)."""
    if not path.exists():
        return []
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return out


def prepare(grid_file: str | Path, out: Path, max_cells: int | None = None, physics_check: bool = False) -> Prepared:
    """Check the grid, and write OUT/'s inputs: the grid, the domain, the meshes and every problem; every trial
    planned with the physics check when `physics_check` (`affpddl evaluate --physics-check`)."""
    grid = load_grid(grid_file)
    cells = grid.cells()[:max_cells] if max_cells else grid.cells()
    try:
        (out / "problems").mkdir(parents=True, exist_ok=True)
        shutil.copyfile(grid.path, out / "grid.toml") if grid.path.resolve() != (out / "grid.toml").resolve() else None
        shutil.copyfile(grid.domain, out / "domain.pddl")
    except OSError as exc:
        raise DiagnosticError([Diagnostic.at_file(str(exc.filename or out), f"cannot write: {exc.strerror}")]) from None
    specs = []
    domain = str((out / "domain.pddl").resolve())
    for cell in cells:
        ref = None
        if cell.tool.mesh:
            src = Path(cell.tool.mesh)
            (out / "meshes").mkdir(exist_ok=True)
            target = out / "meshes" / f"{cell.tool.digest[:16]}{src.suffix}"
            if not target.exists():
                shutil.copyfile(src, target)
            ref = f"../meshes/{target.name}"
        can, tool = names(cell)
        region = None if cell.template.kind == "pick-via-pull" else "pose-1"
        for k in range(grid.perturbations + 1):
            text = problem_text(cell, k, mesh_ref=ref)
            path = out / "problems" / cell.file_name(k)
            if not path.exists() or path.read_text(encoding="utf-8") != text:
                path.write_text(text, encoding="utf-8")
            meta = (("template", cell.template.name), ("template_kind", cell.template.kind),
                    ("template_params", dict(cell.params)), ("family", cell.tool.family),
                    ("family_kind", grid.families[cell.tool.family].kind),
                    ("tool_params", {n: v for n, v in cell.tool.params if n != "file"}),
                    ("tool_file", Path(cell.tool.mesh).name if cell.tool.mesh else None),
                    ("placement", cell.placement), ("seed", cell.seed),
                    ("problem", f"problems/{cell.file_name(k)}"),
                    ("scene_hash", hashlib.sha256(text.encode()).hexdigest()[:16]),
                    ("tool_hash", cell.tool.digest[:16]), ("physics_check", bool(physics_check)))
            specs.append(TrialSpec(f"{cell.id}/{k}", cell.id, k, domain, str(path.resolve()), can, tool, region,
                                   cell.modes, grid.timeout, grid.replans, grid.forced, meta,
                                   str((out / "cache").resolve()), bool(physics_check)))
    return Prepared(grid, cells, specs)


class Progress:
    """A one-line progress report on a terminal (cells done, rate, ETA); silent when not a tty."""

    def __init__(self, specs: list[TrialSpec], done: set[str], stream=sys.stderr) -> None:
        self.stream = stream
        self.on = stream.isatty()
        self.per_cell: dict[str, int] = {}
        for s in specs:
            if s.trial not in done:
                self.per_cell[s.cell] = self.per_cell.get(s.cell, 0) + 1
        self.cells = len({s.cell for s in specs})
        self.done_cells = self.cells - len(self.per_cell)
        self.start_cells = self.done_cells
        self.t0 = time.monotonic()
        self.show()

    def record(self, r: dict) -> None:
        left = self.per_cell.get(r["cell"], 0) - 1
        if left <= 0:
            self.per_cell.pop(r["cell"], None)
            self.done_cells += 1
        else:
            self.per_cell[r["cell"]] = left
        self.show()

    def show(self) -> None:
        if not self.on:
            return
        minutes = (time.monotonic() - self.t0) / 60.0
        new = self.done_cells - self.start_cells
        rate = new / minutes if minutes > 0 else 0.0
        eta = f"{(self.cells - self.done_cells) / rate:.1f} min" if rate > 0 else "?"
        self.stream.write(f"\r{self.done_cells}/{self.cells} cells, {rate:.1f} cells/min, ETA {eta}   ")
        self.stream.flush()

    def close(self) -> None:
        if self.on:
            self.stream.write("\n")
            self.stream.flush()


def evaluate(grid_file: str | Path, out_dir: str | Path, *, jobs: int, ray: str | None = None, use_ray: bool = False,
             max_cells: int | None = None, resume: bool = False, engine=None, physics_check: bool = False) -> dict:
    """Run a grid into out_dir (module docstring); the summary.  KeyboardInterrupt propagates after the
    summary of what was recorded has been written."""
    from affpddl.evaluate import report

    out = Path(out_dir)
    trials_file = out / "trials.jsonl"
    existing = read_trials(trials_file)
    if existing and not resume:
        raise DiagnosticError([Diagnostic.at_file(str(trials_file), "the output folder already holds trials; "
                                                                   "use --resume to go on, or another folder")])
    prepared = prepare(grid_file, out, max_cells, physics_check)
    wanted = {s.trial for s in prepared.specs}
    existing = [r for r in existing if r.get("trial") in wanted]
    done = {r["trial"] for r in existing}
    todo = [s for s in prepared.specs if s.trial not in done]
    if engine is None:
        from affpddl.evaluate.engines import LocalEngine, RayEngine

        engine = RayEngine(ray, jobs) if use_ray else LocalEngine(jobs)
    records = list(existing)
    # rewrite the file with its complete lines only (a torn last line would glue onto the next record)
    trials_file.write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in existing), encoding="utf-8")
    progress = Progress(prepared.specs, done)
    with trials_file.open("a", encoding="utf-8") as sink:
        def on_record(r: dict) -> None:
            sink.write(json.dumps(r, sort_keys=True) + "\n")
            sink.flush()
            records.append(r)
            progress.record(r)

        try:
            engine.run(todo, prepared.grid.deadline, on_record)
        finally:
            progress.close()
            report.write(out, records, prepared.grid.name)
    return report.summarise(records)
