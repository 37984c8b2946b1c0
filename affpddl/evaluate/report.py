"""What an evaluation's trials say: summary.json, summary.md and the pictures, from trials.jsonl alone.

`summarise(records)` groups the trials by template and by family.  Per group, over the cells' nominal
trials (k = 0): cells, accepted, accepted → success (in simulation), rejected, rejected → forced success,
forced tried, limits, errors, crashed / timeout, agreement, and the median time per decision (parse +
geometry + search); over the perturbed trials (k >= 1) of accepted cells: robustness, the fraction that
succeeded.  Agreement: of the nominal trials physics answered (an accepted plan simulated, or a rejection
forced and simulated), the fraction where the planner and physics agree (accepted and succeeded, or
rejected and the forced run failed); a forced run that could not be tried answers nothing.  Every count
comes from the records: summary.json can be recomputed from trials.jsonl.

Pictures (Pillow): `heatmap-TEMPLATE.png`, one panel per family over its parameters that vary (two: a
grid; one: a row; of more, the first two by name, the others pooled in each square), each cell coloured by the success fraction of the nominal trials there (red 0 to green
1; grey: no accepted plan — the letter says why: R rejected, L limit, E error, X crashed or timeout);
`times.png`, histograms of the decision and simulation times.
"""

from __future__ import annotations

import json
import statistics
from collections import Counter, defaultdict
from pathlib import Path


def decision_time(r: dict) -> float | None:
    t = r.get("times") or {}
    if "search" not in t:
        return None
    return t.get("parse", 0.0) + t.get("geometry", 0.0) + t.get("search", 0.0)


def _group(records: list[dict]) -> dict:
    nominal = [r for r in records if r["k"] == 0]
    perturbed = [r for r in records if r["k"] > 0]
    acc = [r for r in nominal if r["verdict"] == "accepted"]
    acc_ok = [r for r in acc if r["sim"] and r["sim"]["success"]]
    rej = [r for r in nominal if r["verdict"] == "rejected"]
    tried = [r for r in rej if r.get("forced") and r["forced"].get("tried")]
    forced_ok = [r for r in tried if r["forced"].get("success")]
    answered = len(acc) + len(tried)
    agree = len(acc_ok) + (len(tried) - len(forced_ok))
    accepted_cells = {r["cell"] for r in acc}
    pert = [r for r in perturbed if r["cell"] in accepted_cells and r["status"] == "done"]
    pert_ok = [r for r in pert if r["verdict"] == "accepted" and r["sim"] and r["sim"]["success"]]
    times = [t for t in (decision_time(r) for r in nominal + perturbed) if t is not None]
    return {
        "cells": len(nominal), "trials": len(records), "accepted": len(acc), "accepted_success": len(acc_ok),
        "rejected": len(rej), "forced_tried": len(tried), "forced_success": len(forced_ok),
        "limit": sum(r["verdict"] == "limit" for r in nominal), "error": sum(r["verdict"] == "error" for r in nominal),
        "crashed": sum(r["status"] == "crashed" for r in records),
        "timeout": sum(r["status"] == "timeout" for r in records),
        "agreement": round(agree / answered, 3) if answered else None, "answered": answered,
        "perturbed": len(pert), "perturbed_success": len(pert_ok),
        "robustness": round(len(pert_ok) / len(pert), 3) if pert else None,
        "decision_s_median": round(statistics.median(times), 2) if times else None,
        "reasons": dict(Counter(r["reason"] for r in nominal if r["reason"]).most_common()),
        "failures": dict(Counter(r["sim"]["failure"] for r in acc if r["sim"] and r["sim"]["failure"]).most_common()),
        "forced_failures": dict(Counter(r["forced"].get("failure") or "success" for r in tried).most_common()),
    }


def summarise(records: list[dict]) -> dict:
    by_template, by_family = defaultdict(list), defaultdict(list)
    for r in records:
        by_template[r.get("template", "?")].append(r)
        by_family[r.get("family", "?")].append(r)
    sims = [r["times"].get("simulate") for r in records if r.get("times", {}).get("simulate") is not None]
    return {"all": _group(records), "templates": {k: _group(v) for k, v in by_template.items()},
            "families": {k: _group(v) for k, v in by_family.items()},
            "simulate_s_median": round(statistics.median(sims), 2) if sims else None}


COLUMNS = [("cells", "cells"), ("accepted", "accepted"), ("accepted_success", "→ success"),
           ("rejected", "rejected"), ("forced_tried", "forced"), ("forced_success", "→ forced success"),
           ("limit", "limit"), ("crashed", "crashed"), ("timeout", "timeout"), ("agreement", "agreement"),
           ("robustness", "robustness"), ("decision_s_median", "s / decision")]


def markdown_table(title: str, groups: dict) -> list[str]:
    lines = [f"| {title} | " + " | ".join(h for _, h in COLUMNS) + " |",
             "| --- |" + " --- |" * len(COLUMNS)]
    for name, g in groups.items():
        lines.append(f"| {name} | " + " | ".join("–" if g[k] is None else str(g[k]) for k, _ in COLUMNS) + " |")
    return lines


def markdown(summary: dict, grid_name: str) -> str:
    a = summary["all"]
    out = [f"# Evaluation: {grid_name}", "",
           f"{a['cells']} cells, {a['trials']} trials: {a['accepted']} accepted, {a['accepted_success']} of them "
           f"succeeded in simulation; {a['rejected']} rejected, {a['forced_tried']} forced, "
           f"{a['forced_success']} of those succeeded; agreement {a['agreement']}, robustness {a['robustness']} "
           f"({a['perturbed_success']} of {a['perturbed']} perturbed starts of accepted cells succeeded).", "",
           "Columns count the cells' nominal trials; robustness counts perturbed starts of accepted cells "
           "(docs/evaluate.md).", ""]
    out += markdown_table("template", summary["templates"]) + [""] + markdown_table("family", summary["families"]) + [""]
    for title, key in (("rejection reason", "reasons"), ("simulation failure (accepted)", "failures"),
                       ("forced run outcome", "forced_failures")):
        rows = [f"| {k} | {v} |" for k, v in a[key].items()] or ["| (none) | 0 |"]
        out += [f"| {title} | cells |", "| --- | --- |", *rows, ""]
    out.append(f"Median simulation time per run: {summary['simulate_s_median']} s.")
    return "\n".join(out) + "\n"


def write(out: Path, records: list[dict], grid_name: str) -> dict:
    summary = summarise(records)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    (out / "summary.md").write_text(markdown(summary, grid_name))
    from affpddl.evaluate import pictures

    pictures.heatmaps(out, records)
    pictures.times(out, records)
    return summary
