"""What `affpddl render` and `simulate --gif` draw: a scene a roboticist reads at a glance.

The scene is drawn even without a plan (the reason in the caption); the camera is framed on the task; the
robot is translucent, so the barrier, the slot and the channel show through it; labels do not overlap; an
optional panel holds a top-down view with a scale bar; the tree picture can collapse each PPA.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image, ImageDraw

from affpddl import exitcodes
from affpddl.cli import main
from affpddl.frontend import load
from affpddl.sim.annotations import _place_labels
from affpddl.sim.render import Camera, Label, bounding_boxes, default_camera, render, task_camera
from affpddl.sim.world import SimWorld

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "tooluse.pddl"
PUSH = ROOT / "problems" / "push-screwdriver.pddl"


def _caption_band(image: Image.Image, rows: int = 18) -> np.ndarray:
    return np.asarray(image.convert("RGB"))[-rows:]


def test_render_draws_the_scene_without_a_plan_with_the_reason_in_the_caption(tmp_path):
    text = PUSH.read_text().replace("(region beyond :shape (box 0.08 0.10 0.12) :pose (1.14 0 0.811))",
                                    "(region beyond :shape (box 0.08 0.10 0.12) :pose (3.0 0 0.811))")
    problem = tmp_path / "far.pddl"
    problem.write_text(text)
    out = tmp_path / "scene.png"
    result = CliRunner().invoke(main, ["render", str(DOMAIN), str(problem), "-o", str(out), "--size", "400,300",
                                       "--tree", str(tmp_path / "tree.svg")])
    assert result.exit_code == exitcodes.NO_PLAN, result.output
    lines = result.stderr.splitlines()
    assert lines[0] == f"wrote {out}" and lines[1].startswith("affpddl: no plan exists: ") and len(lines) == 2
    assert not (tmp_path / "tree.svg").exists()  # no plan, no tree
    image = Image.open(out)
    assert image.size == (400, 300)
    band = _caption_band(image, 60)
    assert (band.min(axis=2) < 80).sum() > 100  # dark text on the light band


def test_the_robot_is_translucent_so_what_is_behind_it_shows(tmp_path):
    task = load(DOMAIN, PUSH)
    with SimWorld.from_scene(task.problem.scene, PUSH.parent) as sim:
        camera = task_camera(sim, ["can", "screwdriver"], 320, 240)
        opaque = np.asarray(render(sim, camera)).astype(int)
        clear = np.asarray(render(sim, camera, robot_alpha=0.35)).astype(int)
        pos, orn = sim_pose = __import__("pybullet").getBasePositionAndOrientation(sim.robot,
                                                                                   physicsClientId=sim.client)
        import pybullet as pb

        pb.resetBasePositionAndOrientation(sim.robot, [0, 0, -1000], orn, physicsClientId=sim.client)
        behind = np.asarray(render(sim, camera)).astype(int)
        pb.resetBasePositionAndOrientation(sim.robot, pos, orn, physicsClientId=sim.client)
    robot = np.any(opaque != behind, axis=2)
    assert robot.sum() > 1000  # the arm is in the picture
    # where the robot is, the picture is 35 % robot and 65 % what is behind it; elsewhere unchanged
    np.testing.assert_allclose(clear[robot], 0.35 * opaque[robot] + 0.65 * behind[robot], atol=1.5)
    assert np.array_equal(clear[~robot], opaque[~robot])
    del sim_pose


def test_the_camera_is_framed_on_the_task():
    """The can, the goal region and the tool fill the picture (their boxes span most of it), at least twice as
    large as in the camera that frames the whole scene and the robot."""
    task = load(DOMAIN, PUSH)
    with SimWorld.from_scene(task.problem.scene, PUSH.parent) as sim:
        region = task.problem.scene.regions["beyond"]
        lo = np.subtract(region.pose.position, np.divide(region.shape.size, 2))
        hi = np.add(region.pose.position, np.divide(region.shape.size, 2))
        camera = task_camera(sim, ["can", "screwdriver"], 400, 300, regions=[(lo, hi)])
        whole = default_camera(sim, 400, 300)
        corners = [[x, y, z] for a, b in bounding_boxes(sim, ["can", "screwdriver"]) + [(lo, hi)]
                   for x in (a[0], b[0]) for y in (a[1], b[1]) for z in (a[2], b[2])]
    uvw = camera.project(corners)
    assert np.all(uvw[:, 2] > 0)
    assert np.all((uvw[:, 0] >= 0) & (uvw[:, 0] <= 400) & (uvw[:, 1] >= 0) & (uvw[:, 1] <= 300))
    assert np.ptp(uvw[:, 0]) > 0.5 * 400 or np.ptp(uvw[:, 1]) > 0.5 * 300
    wide = whole.project(corners)
    assert np.ptp(uvw[:, 0]) * np.ptp(uvw[:, 1]) > 2 * np.ptp(wide[:, 0]) * np.ptp(wide[:, 1])


def test_labels_at_one_point_do_not_overlap():
    camera = Camera(width=400, height=300)
    image = Image.new("RGB", (400, 300), "white")
    p = camera.target
    labels = [Label(p, f"prototype ({k}): Δl 0.01 m, width ≤ 0.090 m") for k in ("hook", "flat-end", "sharp")]
    boxes = _place_labels(ImageDraw.Draw(image), image.size, camera, labels + [labels[0]])
    assert len(boxes) == 3  # the repeated label is drawn once
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1], (a, b)


def test_render_with_the_inset_and_the_collapsed_tree(tmp_path):
    out, tree = tmp_path / "scene.png", tmp_path / "tree.svg"
    result = CliRunner().invoke(main, ["render", str(DOMAIN), str(PUSH), "-o", str(out), "--size", "400,300",
                                       "--inset", "--tree", str(tree), "--tree-collapse"])
    assert result.exit_code == 0, result.output
    image = Image.open(out)
    assert image.size[1] == 300 and image.size[0] > 400 + 100  # the panel on the right
    panel = np.asarray(image.convert("RGB"))[:, 400:]
    assert (panel.min(axis=2) < 60).sum() > 200  # the scale bar, its text, the key
    assert _caption_band(image)[:, :400].min() < 80  # the plan in the caption
    assert 'class="ppa"' in tree.read_text() and 'class="legend"' in tree.read_text()
