"""Where the IPC benchmark corpus is (read in place, never copied), and its files; where the analysis cache is; the
Fetch-beside-a-table fixture of the motion-model tests (`fetch`).

A test that takes an `ipc_domain` argument runs once per corpus domain and is
skipped when the corpus is absent.

The analysis cache (affpddl.cache) of a test run is a fresh temporary folder, set in AFFPDDL_CACHE_DIR before any
test runs (and so inherited by every subprocess a test starts): no test reads or writes the user's cache, and none
depends on what an earlier run left there.  It is removed at the end of the run.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import NamedTuple

import pytest


_CACHE: list[str] = []


def pytest_configure(config: pytest.Config) -> None:
    folder = tempfile.mkdtemp(prefix="affpddl-test-cache-")
    _CACHE.append(folder)
    os.environ["AFFPDDL_CACHE_DIR"] = folder


def pytest_unconfigure(config: pytest.Config) -> None:
    while _CACHE:
        shutil.rmtree(_CACHE.pop(), ignore_errors=True)


def ipc_dir() -> Path:
    """$AFFPDDL_IPC, or ../shared/benchmarks/ipc beside the checkout."""
    env = os.environ.get("AFFPDDL_IPC")
    return Path(env) if env else Path(__file__).resolve().parents[2] / "shared" / "benchmarks" / "ipc"


class IpcDomain(NamedTuple):
    name: str
    domain: Path
    problems: tuple[Path, ...]  # in natural order (p2 before p10): the smallest first


def _natural(path: Path) -> list:
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", path.name)]


def ipc_domains() -> list[IpcDomain]:
    """Every corpus folder with a domain.pddl; [] when the corpus is absent."""
    root = ipc_dir()
    if not root.is_dir():
        return []
    out = []
    for folder in sorted(p for p in root.iterdir() if (p / "domain.pddl").is_file()):
        problems = sorted((p for p in folder.glob("*.pddl") if p.name != "domain.pddl"), key=_natural)
        out.append(IpcDomain(folder.name, folder / "domain.pddl", tuple(problems)))
    return out


def ipc_pairs() -> list[tuple[Path, Path]]:
    """Every (domain, problem) pair of the corpus."""
    return [(d.domain, p) for d in ipc_domains() for p in d.problems]


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    if "ipc_domain" in metafunc.fixturenames:
        domains = ipc_domains()
        if domains:
            metafunc.parametrize("ipc_domain", domains, ids=[d.name for d in domains])
        else:
            skip = pytest.mark.skip(reason=f"IPC corpus not found at {ipc_dir()} (set AFFPDDL_IPC)")
            metafunc.parametrize("ipc_domain", [pytest.param(None, marks=skip)], ids=["no-corpus"])


@pytest.fixture()
def fetch():
    """The Fetch robot model (torso at 0.2 m) beside a 1.2 m table, keeping the reach checks' 8 mm margin: the
    scene of the motion-model tests that plan paths without a problem file."""
    from affpddl.semattach.kinematics import RobotModel, pose_matrix

    robot = RobotModel.fetch(torso=0.2)
    robot.add_box("table", (1.2, 1.2, 0.75), pose_matrix((1.0, 0.0, 0.375)))
    robot.set_margin(0.008)
    return robot
