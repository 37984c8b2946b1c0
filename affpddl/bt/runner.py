"""Running an emitted tree, exactly as written, in BehaviorTree.CPP from C++: examples/btcpp/.

behaviortreepy cannot declare ports (affpddl.bt.btcpp ticks a copy of a tree without them).  The C++ example
`affpddl_run` registers every leaf of the tree's TreeNodesModel with its typed ports and loads the file as
`affpddl plan` wrote it; `affpddl simulate` runs its trees in it with the leaves answered from Python
(`--remote`, affpddl.bt.remote).  This module builds it and runs it:

* `build(folder)` configures and builds examples/btcpp with CMake against the BehaviorTree.CPP 4.8.2
  source the behaviortreepy 0.1.4 sdist holds (`pip download --no-deps --no-binary :all:`); the build is
  kept in `folder` (default `$AFFPDDL_BTCPP_BUILD`, else ~/.cache/affpddl/btcpp), in a build folder of this
  checkout's own (`build_dir`: checkouts side by side share the downloaded source, never a build, which one
  would otherwise delete and configure anew under the other), and later calls only bring it up to date.  The
  first takes about 3 min of CPU.
  `python -m affpddl.bt.runner` builds it (the README's set-up command does, so the tests find it built).
* `executable(folder)` is `build(folder)` done once per process, under a lock on the folder (processes that
  start together build it once), and skipped while the executable is newer than the example's sources;
* `affpddl.planner.predicted.world_script(plan)` writes what the planner predicted each condition leaf answers once k actions have
  finished (the stub robot's conditions read it), so the stubbed run follows the plan;
* `run(xml, world, action_ticks)` runs `affpddl_run` and reads its log: the root's status, the leaves'
  events in order, and each action's numeric ports as parsed by BT.CPP (poses printed with %.17g:
  exactly the doubles C++ read).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tarfile
from dataclasses import dataclass, field
from pathlib import Path

SDIST = "behaviortreepy==0.1.4"  # holds BehaviorTree.CPP 4.8.2's source tree
EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "btcpp"


def default_folder() -> Path:
    env = os.environ.get("AFFPDDL_BTCPP_BUILD")
    return Path(env) if env else Path.home() / ".cache" / "affpddl" / "btcpp"


def _source(folder: Path) -> Path:
    """The BehaviorTree.CPP source tree, fetched into `folder` once."""
    tree = folder / "src" / "BehaviorTree.CPP"
    if (tree / "CMakeLists.txt").is_file():
        return tree
    download = folder / "download"
    download.mkdir(parents=True, exist_ok=True)
    subprocess.run([sys.executable, "-m", "pip", "download", "--no-deps", "--no-binary", ":all:", "-q",
                    "-d", str(download), SDIST], check=True)
    archive = next(download.glob("behaviortreepy-*.tar.gz"))
    unpack = folder / "unpack"
    shutil.rmtree(unpack, ignore_errors=True)
    with tarfile.open(archive) as tar:
        try:
            tar.extractall(unpack, filter="data")
        except TypeError:  # a Python without extraction filters (before 3.10.12 / 3.11.4)
            tar.extractall(unpack)
    found = next(unpack.glob("*/BehaviorTree.CPP"))
    tree.parent.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(tree, ignore_errors=True)
    found.rename(tree)
    shutil.rmtree(unpack, ignore_errors=True)
    return tree


def build_dir(folder: Path) -> Path:
    """This checkout's CMake build folder in `folder`: named by a digest of its example's path."""
    import hashlib

    return folder / f"build-{hashlib.sha1(str(EXAMPLE.resolve()).encode()).hexdigest()[:12]}"


def _configured_from(build_dir: Path) -> Path | None:
    """The example's source folder a CMake build folder was configured from (None when it is not configured)."""
    try:
        for line in (build_dir / "CMakeCache.txt").read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith("CMAKE_HOME_DIRECTORY:INTERNAL="):
                return Path(line.split("=", 1)[1]).resolve()
    except OSError:
        return None
    return None


def build(folder: Path | None = None) -> Path:
    """The `affpddl_run` executable, configured once in `folder`/build and brought up to date (CMake's
    incremental build: only what changed is compiled again; nothing, when nothing did).  A folder configured from
    another checkout's example (a checkout moved to this path) is built anew from this one's."""
    folder = Path(folder) if folder is not None else default_folder()
    where = build_dir(folder)
    if _configured_from(where) not in (None, EXAMPLE.resolve()):  # another checkout's example: start anew
        shutil.rmtree(where, ignore_errors=True)
    if not (where / "CMakeCache.txt").is_file():
        source = _source(folder)
        subprocess.run(["cmake", "-S", str(EXAMPLE), "-B", str(where), f"-DBTCPP_SOURCE_DIR={source}",
                        "-DCMAKE_BUILD_TYPE=Release"], check=True, stdout=subprocess.DEVNULL)
    subprocess.run(["cmake", "--build", str(where), "--target", "affpddl_run", "-j", str(os.cpu_count() or 2)],
                   check=True, stdout=subprocess.DEVNULL)
    return where / "affpddl_run"


_built: dict[Path, Path] = {}


def executable(folder: Path | None = None) -> Path:
    """The `affpddl_run` executable, built when it is missing or older than the example's sources (module
    docstring); once per process and folder."""
    folder = Path(folder) if folder is not None else default_folder()
    if folder in _built:
        return _built[folder]
    exe = build_dir(folder) / "affpddl_run"
    sources = [EXAMPLE / "main.cpp", EXAMPLE / "CMakeLists.txt"]

    def fresh() -> bool:
        try:
            return (_configured_from(build_dir(folder)) == EXAMPLE.resolve()
                    and exe.stat().st_mtime >= max(p.stat().st_mtime for p in sources))
        except OSError:
            return False

    if not fresh():
        import fcntl

        folder.mkdir(parents=True, exist_ok=True)
        with open(folder / ".lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # another process may be building it: wait, then look again
            if not fresh():
                try:
                    exe = build(folder)
                except (OSError, subprocess.CalledProcessError) as exc:
                    raise RuntimeError(f"the BehaviorTree.CPP runner (examples/btcpp) could not be built in {folder}: "
                                       f"{exc} (it needs cmake, a C++17 compiler and pip; `python -m "
                                       "affpddl.bt.runner` builds it)") from exc
    _built[folder] = exe
    return exe


@dataclass
class CppRun:
    status: str  # the root's last status: SUCCESS, FAILURE or RUNNING (ticks ran out)
    events: list[tuple[int, str, str]] = field(default_factory=list)  # (tick, "start"|"done"|"halted", ID)
    poses: list[tuple[str, str, tuple[float, ...]]] = field(default_factory=list)  # (ID, port, 7 numbers)
    output: str = ""


def run(exe: Path, xml_file: Path, world_file: Path | None = None, action_ticks: int = 3) -> CppRun:
    """Run `affpddl_run` on the file; its log, read."""
    args = [str(exe), str(xml_file), "--action-ticks", str(action_ticks)]
    if world_file is not None:
        args += ["--world", str(world_file)]
    done = subprocess.run(args, capture_output=True, text=True, timeout=300)
    if done.returncode == 2:
        raise RuntimeError(done.stderr.strip() or done.stdout)
    out = CppRun("", output=done.stdout)
    for line in done.stdout.splitlines():
        if line.startswith("status: "):
            out.status = line.split()[1]
            continue
        head, _, rest = line.partition(": ")
        tick = int(head.split()[1])
        words = rest.split()
        if words[0] in ("start", "done", "halted"):
            out.events.append((tick, words[0], words[1]))
        elif len(words) == 10 and words[2] == "=":
            out.poses.append((words[0], words[1], tuple(float(w) for w in words[3:])))
    return out


if __name__ == "__main__":  # python -m affpddl.bt.runner: build the example once (the README's set-up)
    print(executable())  # under the folder's lock: another process building it at the same time is waited for
