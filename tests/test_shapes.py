"""Shape analysis (affpddl.semattach.shapes): superquadric fitter, parts, tool predicates.

The 44 labelled fixtures (tests/shapes_fixtures.py) are analysed once per session (CoACD is the slow part).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import trimesh  # noqa: E402 - installed with the project: a missing one must fail, not skip

from scipy.spatial.transform import Rotation  # noqa: E402

from affpddl.semattach.shapes import analyse_parts, cache_info, describe_tool, fit_superquadric  # noqa: E402
from affpddl.semattach.shapes.parts import union_primitives  # noqa: E402
from affpddl.semattach.shapes.superquadric import residuals_and_jacobian  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import shapes_fixtures as fx  # noqa: E402


# ---------------------------------------------------------------- superquadric
@pytest.mark.parametrize("e", [(0.6, 0.8), (0.1, 0.1), (1.0, 1.0), (1.9, 0.2)])
def test_analytic_jacobian_matches_finite_differences(e):
    rng = np.random.default_rng(3)
    P = rng.normal(size=(80, 3)) * 0.05
    theta = np.array([0.05, 0.03, 0.02, *e, 0.01, -0.01, 0.005, 0.1, -0.2, 0.3])
    R0 = Rotation.random(random_state=1).as_matrix()
    _, J = residuals_and_jacobian(theta, P, R0)
    Jn = np.empty_like(J)
    for i in range(theta.size):
        h = 1e-7 * max(1.0, abs(theta[i]))
        d = np.zeros_like(theta)
        d[i] = h
        Jn[:, i] = (residuals_and_jacobian(theta + d, P, R0, jac=False)[0]
                    - residuals_and_jacobian(theta - d, P, R0, jac=False)[0]) / (2 * h)
    scale = np.maximum(np.abs(Jn).max(axis=0), 1e-9)
    assert np.all(np.abs(J - Jn).max(axis=0) / scale < 1e-5)


def test_small_exponents_do_not_overflow():
    P = np.array([[1.0, 1.0, 1.0], [1e-9, 0, 0], [0.5, -0.2, 3.0]])
    r, J = residuals_and_jacobian(np.array([0.01, 0.01, 0.01, 0.1, 0.1, 0, 0, 0, 0, 0, 0]), P, np.eye(3))
    assert np.all(np.isfinite(r)) and np.all(np.isfinite(J))


def _noisy(mesh, n, seed):
    pts, _ = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return pts + np.random.default_rng(seed).normal(scale=0.001, size=pts.shape)


SHAPES = [
    ("box", lambda: trimesh.creation.box((0.2, 0.05, 0.04)), (0.1, 0.025, 0.02)),
    ("cylinder", lambda: trimesh.creation.cylinder(0.02, 0.15, sections=64), (0.02, 0.02, 0.075)),
    ("box2", lambda: trimesh.creation.box((0.12, 0.08, 0.05)), (0.06, 0.04, 0.025)),
]


@pytest.mark.parametrize("name,make,truth", SHAPES)
@pytest.mark.parametrize("seed", range(4))
def test_superquadric_recovers_sizes_in_random_poses(name, make, truth, seed):
    mesh = make()
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=100 + seed).as_matrix()
    T[:3, 3] = np.random.default_rng(seed).uniform(-1, 1, 3)
    mesh.apply_transform(T)
    sq = fit_superquadric(_noisy(mesh, 700, seed))
    err = np.abs(np.sort(sq.a) / np.sort(truth) - 1)
    assert err.max() < 0.02, (name, sq.sizes, truth)
    assert np.linalg.norm(sq.t - T[:3, 3]) < 0.002
    if name.startswith("box"):
        assert max(sq.shape) < 0.25  # square-edged in both directions
    else:
        # ε1 ~ 0.1 along the axis (flat caps), ε2 ~ 1 around it (round)
        assert min(sq.shape) < 0.25 and max(sq.shape) > 0.8


def test_superquadric_fit_is_deterministic():
    mesh = trimesh.creation.cylinder(0.02, 0.15, sections=64)
    P = _noisy(mesh, 600, 7)
    assert fit_superquadric(P) == fit_superquadric(P.copy())


# ---------------------------------------------------------------- parts and cache
def test_a_second_analysis_of_the_same_geometry_is_a_cache_hit():
    """Keyed by the geometry, not the object (the speed-up is measured in bench/shapes.py)."""
    tool = fx.build("l_hook90_0", (fx.l_hook, (0.35, 0.02, 0.08, 90)), True, seed=5)
    mesh = tool.mesh.copy()
    mesh.apply_translation([1e-4, 0, 0])  # geometry no other test analyses
    hits = cache_info()["hits"]
    first = analyse_parts(mesh)
    second = analyse_parts(mesh.copy())  # same geometry, another object
    assert second is first and cache_info()["hits"] == hits + 1
    assert len(first.parts) == 2  # an L splits into its two arms


def test_analysis_does_not_read_how_parts_were_listed():
    prims, _, _ = fx.l_hook(0.4, 0.02, 0.09, 90)
    a = describe_tool(union_primitives(prims))
    b = describe_tool(union_primitives(prims[::-1]))
    assert (a.has_hook, a.has_flat_end, a.has_sharp_end) == (b.has_hook, b.has_flat_end, b.has_sharp_end)
    assert abs(a.length - b.length) < 1e-6


# ---------------------------------------------------------------- predicates on the labelled set
@pytest.fixture(scope="module")
def verdicts():
    out = []
    for tool in fx.tools():
        d = describe_tool(tool.mesh, noise=0.001)
        far = tool.world([tool.length, 0, 0])
        e0, e1 = d.ends
        pos, neg = (e0, e1) if np.linalg.norm(np.subtract(e0.tip, far)) < np.linalg.norm(np.subtract(e1.tip, far)) \
            else (e1, e0)
        out.append((tool, d, pos, neg))
    return out


def test_labelled_set_is_large_and_varied(verdicts):
    names = {t.name.rstrip("0123456789_") for t, *_ in verdicts}
    assert len(verdicts) >= 40
    assert {"stick_box", "rod_round", "stick_sharp", "l_hook", "t_head", "crook", "book", "screwdriver",
            "hammer"} <= names


def _accuracy(rows):
    rows = list(rows)
    wrong = [name for name, ok in rows if not ok]
    return 1 - len(wrong) / len(rows), wrong


def test_has_hook_accuracy(verdicts):
    acc, wrong = _accuracy((t.name, d.has_hook == t.has_hook) for t, d, *_ in verdicts)
    assert acc >= 0.95, wrong


@pytest.mark.parametrize("k,attr", [(0, "flat"), (1, "sharp")])
def test_end_predicate_accuracy(verdicts, k, attr):
    rows = []
    for t, d, pos, neg in verdicts:
        for label, end in ((t.end_pos, pos), (t.end_neg, neg)):
            if label is not None:
                rows.append((f"{t.name}{'+' if end is pos else '-'}", getattr(end, attr) == label[k]))
    acc, wrong = _accuracy(rows)
    assert len(rows) >= 80
    assert acc >= 0.95, wrong


def test_length_and_reasons(verdicts):
    for t, d, pos, neg in verdicts:
        assert abs(d.length - t.length) < 0.01 * t.length + 1e-3, t.name
        assert d.reasons and all(isinstance(r, str) for r in d.reasons)
        for e in (pos, neg):
            assert "area ratio" in e.reason or "face" in e.reason
        if d.has_hook:
            assert any("hook at" in r for r in d.reasons)


def test_widths_of_simple_sticks(verdicts):
    by = {t.name: d for t, d, *_ in verdicts}
    assert by["stick_box1"].width == pytest.approx(0.03, abs=1e-3)
    assert by["stick_box1"].thickness == pytest.approx(0.015, abs=1e-3)
    assert by["stick_cyl3"].width == pytest.approx(0.04, abs=1.5e-3)
    assert by["book0"].width == pytest.approx(0.156, abs=2e-3)
