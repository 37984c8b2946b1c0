"""Regenerate the README's evaluation figures: the bundled grid's summary table and its success heat maps.

    python bench/readme_grid.py [--jobs 2] [--from OUT]

Runs `affpddl evaluate bench/grids/tooluse.toml` into a fresh folder (or reads a finished run's OUT/ with
`--from`), copies its heat maps and time plot into docs/images/grid/, and rewrites the README's block between
the `<!-- grid:begin -->` and `<!-- grid:end -->` markers: the run's one-line result, when and how long it
took, the per-template table and the pictures.  Nothing else in the README is touched.  The whole grid takes
about a quarter of an hour on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from affpddl.evaluate.report import markdown_table  # noqa: E402
from affpddl.evaluate.runner import evaluate  # noqa: E402

GRID = ROOT / "bench" / "grids" / "tooluse.toml"
IMAGES = ROOT / "docs" / "images" / "grid"
BEGIN, END = "<!-- grid:begin -->", "<!-- grid:end -->"


def block(summary: dict, minutes: float | None, jobs: int | None, pictures: list[str]) -> str:
    """The README's text for one run's summary."""
    a = summary["all"]
    took = f", {minutes:.1f} min on {jobs} workers" if minutes is not None else ""
    lines = [BEGIN, "",
             f"The whole bundled grid ({time.strftime('%Y-%m-%d')}{took}; one perturbed start per cell): "
             f"{a['cells']} cells, {a['accepted']} accepted and {a['accepted_success']} of those succeeded in "
             f"simulation; {a['rejected']} rejected, {a['forced_tried']} of them forced, {a['forced_success']} of "
             f"which succeeded (false rejections); {a['perturbed_success']} of {a['perturbed']} perturbed starts "
             f"of accepted cells succeeded; {a.get('crashed', 0)} trials crashed.", ""]
    lines += markdown_table("template", summary["templates"]) + [""]
    lines += [f"![{Path(p).stem}](docs/images/grid/{p})" for p in pictures] + ["", END]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--from", dest="source", type=Path, help="a finished `affpddl evaluate` output folder")
    args = parser.parse_args()
    minutes = None
    with tempfile.TemporaryDirectory(prefix="affpddl-readme-grid-") as folder:
        out = args.source
        if out is None:
            out = Path(folder) / "out"
            t0 = time.perf_counter()
            evaluate(GRID, out, jobs=args.jobs)
            minutes = (time.perf_counter() - t0) / 60.0
        summary = json.loads((out / "summary.json").read_text())
        IMAGES.mkdir(parents=True, exist_ok=True)
        pictures = sorted(p.name for p in out.glob("heatmap-*.png")) + ["times.png"]
        for name in pictures:
            shutil.copyfile(out / name, IMAGES / name)
    readme = ROOT / "README.md"
    text = readme.read_text()
    pattern = re.compile(re.escape(BEGIN) + ".*?" + re.escape(END), re.S)
    if not pattern.search(text):
        sys.exit(f"README.md has no {BEGIN} ... {END} block to rewrite")
    new = block(summary, minutes, args.jobs if args.source is None else None, pictures)
    readme.write_text(pattern.sub(lambda _: new, text, count=1))
    print(f"README.md: grid block rewritten; pictures in {IMAGES.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
