"""affpddl: an extended-PDDL compiler and semantic backward planner for robot tool use.

The Python API (affpddl.api): `load(domain, problem)`, `plan(task, ...)` -> a Plan (`.tree`, `.xml()`,
`.steps`, `.geometry`, `.stats`), `simulate(task, ...)`, `explain(task, ...)`.  Imported on first use, so
that `import affpddl` stays cheap for the command line.
"""

__version__ = "0.1.0"

__all__ = ["load", "plan", "simulate", "explain", "NoPlan", "Plan", "Task"]


def __getattr__(name: str):
    if name in __all__:
        from affpddl import api

        return getattr(api, name)
    raise AttributeError(f"module 'affpddl' has no attribute {name!r}")
