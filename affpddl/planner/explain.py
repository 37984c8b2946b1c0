"""The reasoning of the semantic planner, step by step, in the thesis's terms."""

from __future__ import annotations

import dataclasses

from affpddl.planner.expansion import ExpansionResult, Trace


def explain_text(result: ExpansionResult, notes: list[str] = ()) -> str:
    """The trace as numbered steps; `notes` are the attachments' own decisions (the tool prototype,
    each candidate tool accepted or rejected and why, the grasp), listed after the steps."""
    lines: list[str] = []
    n = 0
    for step in result.trace:
        if step.kind == "expand":
            n += 1
            lines.append(f"{n}. {step.condition} fails in the predicted state.")
            if step.tuples:
                lines.append(f"   Its RelationTuples: {' '.join(step.tuples)}.")
            if step.changeable:
                lines.append(f"   Dispositions that can change: {'; '.join(step.changeable)}.")
            if step.unchangeable:
                lines.append(f"   Dispositions that cannot change: {'; '.join(step.unchangeable)}.")
            for r in step.relevant:
                lines.append(f"   Relevant: {r}.")
            for r in step.rejected:
                lines.append(f"   Rejected: {r}.")
            if step.dependent:
                lines.append(f"   Dependent siblings, satisfied together as postconditions: {', '.join(step.dependent)}.")
            lines.append(f"   Chosen: {step.chosen}.")
            if step.brought_down:
                lines.append(f"   {step.brought_down} depends on how {step.chosen} turns out: it is brought down after it.")
        elif step.kind == "reorder":
            n += 1
            lines.append(f"{n}. Conflict: {step.note}.")
        elif step.kind == "exhausted":
            lines.append(f"   Every way to achieve {step.condition} here failed; backtracking.")
        elif step.kind == "backtrack":
            lines.append(f"   Backtracking: {step.note}.")
        elif step.kind == "success":
            lines.append(f"The tree succeeds against the predicted state: {step.note}.")
        elif step.kind == "alternative":
            lines.append(f"   Alternative for {step.condition}: {step.chosen}, {step.note}.")
        elif step.kind == "fail":
            lines.append(f"No plan: {step.note}.")
    if notes:
        lines.append("Geometric decisions (semantic attachments):")
        lines.extend(f"- {note}" for note in notes)
    return "\n".join(lines) + "\n"


def trace_data(trace: list[Trace]) -> list[dict]:
    return [{k: v for k, v in dataclasses.asdict(t).items() if v} for t in trace]
