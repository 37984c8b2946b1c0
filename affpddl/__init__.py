"""affpddl: an extended-PDDL compiler and semantic backward planner for robot tool use."""

__version__ = "0.1.0"
