"""Tool shape analysis from geometry alone (thesis ch. 5.1.2): convex parts, superquadrics, tool predicates.

    analyse_parts(mesh)      -> PartAnalysis   CoACD parts + one superquadric per part (cached by geometry)
    describe_tool(mesh)      -> ToolDescriptor length, width, hooks, flat/sharp ends, with reasons
    fit_superquadric(points) -> Superquadric   least squares with an analytic Jacobian
    union_primitives(meshes) -> Trimesh        one watertight mesh from a compound body

Needs the optional dependencies scipy, trimesh, manifold3d and coacd.
"""

from .parts import Part, PartAnalysis, analyse_parts, cache_info, clear_cache, union_primitives
from .predicates import EndDescriptor, HookDescriptor, Region, Thresholds, ToolDescriptor, describe_tool
from .superquadric import Superquadric, fit_superquadric

__all__ = [
    "Part", "PartAnalysis", "analyse_parts", "cache_info", "clear_cache", "union_primitives",
    "EndDescriptor", "HookDescriptor", "Region", "Thresholds", "ToolDescriptor", "describe_tool",
    "Superquadric", "fit_superquadric",
]
