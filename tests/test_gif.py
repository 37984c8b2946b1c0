"""GIF frames are rendered off the physics loop (sim.gif.GifRecorder) and show what the world showed.

A frame taken in the loop is the world's state; set again later, it renders to the very image the world gave at
that moment.  The forked renderer and the in-process fallback write the same GIF.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageSequence

from affpddl.frontend import load
from affpddl.sim import gif as G
from affpddl.sim import render as R
from affpddl.sim.world import SimWorld

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def sim():
    task = load(ROOT / "domains" / "tooluse.pddl", ROOT / "problems" / "push-screwdriver.pddl")
    with SimWorld.from_scene(task.problem.scene, ROOT / "problems") as world:
        yield world


def _push_can(sim: SimWorld) -> None:
    """Something that moves: the arm's joints driven away from home, the world stepped."""
    q = np.asarray(sim.arm_angles(), dtype=float)
    sim.set_arm(list(q + 0.15))
    sim.step(48)


def test_a_state_set_again_renders_as_the_world_did(sim):
    camera = R.default_camera(sim, 160, 120)
    joints = G._moving_joints(sim.client)
    _push_can(sim)
    state = G._state(sim.client, joints)
    live = np.asarray(R.render(sim, camera))
    sim.set_arm(list(np.asarray(sim.arm_angles()) - 0.3))
    sim.step(48)
    assert not np.array_equal(np.asarray(R.render(sim, camera)), live)  # the world moved on
    G._set_state(sim.client, state)
    assert np.array_equal(np.asarray(R.render(sim, camera)), live)


def _frames(path: Path) -> list[np.ndarray]:
    return [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(Image.open(path))]


def test_the_forked_renderer_and_the_fallback_write_the_same_gif(sim, tmp_path, monkeypatch):
    forked = tmp_path / "forked.gif"
    with G.GifRecorder(sim, forked, every=24, width=160, height=120) as gif:
        assert gif._worker is not None
        _push_can(sim)
    assert len(_frames(forked)) == len(gif.frames) == 3
    after = G._state(sim.client, gif._joints)
    # the same states through the fallback: rendered in this process at save(), the world's state restored
    monkeypatch.setattr(G.GifRecorder, "fork", False)
    here = G.GifRecorder(sim, tmp_path / "here.gif", every=24, camera=gif.camera, width=160, height=120)
    assert here._worker is None
    here.frames = list(gif.frames)
    here.save()
    restored = G._state(sim.client, gif._joints)
    for (b, pos, orn, js, q), (b2, pos2, orn2, js2, q2) in zip(restored, after):
        assert (b, js) == (b2, js2) and np.allclose(pos + orn + q, pos2 + orn2 + q2, rtol=0, atol=1e-12)
    a, b = _frames(forked), _frames(tmp_path / "here.gif")
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))
