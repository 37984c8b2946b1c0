"""Running an emitted tree exactly as written in BehaviorTree.CPP, its leaves answered from Python.

behaviortreepy cannot declare a node's ports (affpddl.bt.btcpp), so it cannot load the XML `affpddl plan`
writes.  The C++ example (examples/btcpp, built by affpddl.bt.runner) can: it registers every leaf of the
file's TreeNodesModel with its typed ports.  Started with `--remote`, its leaves ask this process over a pipe
(the protocol is in examples/btcpp/main.cpp): BT.CPP loads and ticks the file, reads each leaf's ports, and
sends them; the callbacks here answer.

`run_emitted(xml_text, condition_fn, action_fn, state, max_ticks)` has `tick.run`'s callbacks and result:

* a leaf is handed to the callbacks as BT.CPP read it: `model.Condition` / `model.Action` with its ID, every
  port (name, value) -- string ports as written, poses as the numbers BT.CPP parsed (``x;y;z;qx;qy;qz;qw``,
  ``|`` between the poses of a list; `affpddl.planner.ports.parse_pose`) -- in the order of the TreeNodesModel's
  ports (sorted by name), and no link;
* `condition_fn(leaf, state) -> bool`; `action_fn(leaf, state) -> new state | None` is called on the tick
  after the one that starts the action (as `tick.run` and `btcpp.run_in_btcpp` do), or `action_ticks` ticks
  after it;
* the trace has one `Tick` per tick (the root's status, the leaves' events, the state after it); an event's
  path is ``ID#UID``: BT.CPP's number of the node instance, so two leaves with the same ID and ports are told
  apart.

An exception in a callback stops the run (the C++ side is told to stop, the process is ended) and is raised
again.  BT.CPP refusing the file (an unknown node, a port value that is not a pose) raises `RemoteError` with
its message.
"""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Any

from affpddl.bt import model as m
from affpddl.bt.tick import ActionFn, ConditionFn, Outcome, Status, Tick

_UNESCAPE = (("%20", " "), ("%0A", "\n"), ("%0D", "\r"), ("%25", "%"))


class RemoteError(RuntimeError):
    """BehaviorTree.CPP refused the tree, or the runner stopped without finishing."""


def _value(word: str) -> str:
    for code, char in _UNESCAPE:
        word = word.replace(code, char)
    return word


def _leaf(kind: str, words: list[str]) -> m.Leaf:
    node_id = words[0]
    ports = tuple((k, _value(v)) for k, _, v in (w.partition("=") for w in words[1:]))
    return (m.Condition if kind == "check" else m.Action)(node_id, ports, None)


def run_emitted(
    xml_text: str,
    condition_fn: ConditionFn,
    action_fn: ActionFn,
    state: Any,
    max_ticks: int = 1000,
    *,
    action_ticks: int = 1,
    exe: Path | None = None,
    folder: Path | None = None,
) -> Outcome:
    """Tick the tree of `xml_text` (as `affpddl plan` writes it) in BehaviorTree.CPP from `state` until the root
    returns SUCCESS or FAILURE, at most `max_ticks` ticks (module docstring).  `exe`: the runner (default: built
    by `affpddl.bt.runner.executable(folder)`)."""
    import tempfile

    from affpddl.bt import runner

    if action_ticks < 1:
        raise ValueError(f"action_ticks must be >= 1, not {action_ticks}")
    exe = exe if exe is not None else runner.executable(folder)
    with tempfile.TemporaryDirectory(prefix="affpddl-tree-") as tmp:
        path = Path(tmp) / "tree.xml"
        path.write_text(xml_text, encoding="utf-8")
        proc = subprocess.Popen([str(exe), str(path), "--remote", "--max-ticks", str(max_ticks)],
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                bufsize=1)
        try:
            return _converse(proc, condition_fn, action_fn, state, action_ticks)
        finally:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
            for stream in (proc.stdin, proc.stdout, proc.stderr):
                if stream is not None:
                    stream.close()


def _converse(proc: subprocess.Popen, condition_fn, action_fn, state, action_ticks: int) -> Outcome:
    box: dict[str, Any] = {"state": state}
    executed: list[m.Action] = []
    events: list = []
    trace: list[Tick] = []
    leaves: dict[str, m.Action] = {}  # "ID#UID" -> the action started there, as BT.CPP read it
    running: dict[str, int] = {}  # ticks since the action's start
    error: BaseException | None = None
    status = Status.IDLE

    def answer(text: str) -> None:
        proc.stdin.write(text + "\n")
        proc.stdin.flush()

    for line in proc.stdout:
        words = line.rstrip("\n").split(" ")
        kind = words[0]
        if kind == "status:":
            status = Status[words[1]]
            break
        if error is not None:  # stopping: answer whatever is still asked (halts) without calling back
            answer({"check": "0", "start": "FAILURE", "running": "FAILURE", "halt": "ok", "tick": "stop"}.get(kind, ""))
            continue
        try:
            if kind == "tick":
                status = Status[words[2]]
                trace.append(Tick(status, tuple(events), box["state"]))
                events.clear()
                answer("stop" if status in (Status.SUCCESS, Status.FAILURE) else "go")
                continue
            key = f"{words[2]}#{words[1]}"
            if kind == "check":
                ok = bool(condition_fn(_leaf(kind, words[2:]), box["state"]))
                events.append((key, Status.SUCCESS if ok else Status.FAILURE))
                answer("1" if ok else "0")
            elif kind == "start":
                leaves[key] = _leaf(kind, words[2:])
                running[key] = 0
                events.append((key, Status.RUNNING))
                answer("RUNNING")
            elif kind == "running":
                running[key] += 1
                if running[key] < action_ticks:
                    answer("RUNNING")
                    continue
                leaf = leaves[key]
                new_state = action_fn(leaf, box["state"])
                if new_state is None:
                    events.append((key, Status.FAILURE))
                    answer("FAILURE")
                else:
                    box["state"] = new_state
                    executed.append(leaf)
                    events.append((key, Status.SUCCESS))
                    answer("SUCCESS")
            elif kind == "halt":
                events.append((key, Status.IDLE))
                answer("ok")
            else:
                raise RemoteError(f"the BehaviorTree.CPP runner said: {line.strip()}")
        except BaseException as exc:  # noqa: BLE001 -- raised again once the runner is stopped
            error = exc
            answer({"check": "0", "start": "FAILURE", "running": "FAILURE", "halt": "ok"}.get(kind, "stop"))
    else:
        proc.wait()
        message = proc.stderr.read().strip()
        if error is None:
            raise RemoteError(message or f"the BehaviorTree.CPP runner ended with exit code {proc.returncode}")
    if error is not None:
        raise error
    return Outcome(status, executed, trace)  # the halts of the runner's last haltTree() are not a tick
