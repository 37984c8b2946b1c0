"""Loading a URDF into Pinocchio: the model on a free-flyer root and its collision geometry, or a `URDFError`
saying why the file cannot be used (not well-formed, not a <robot>, refused by urdfdom, a mesh missing).

The pre-scan for DTDs and entities (`affpddl.model.urdf.scan_urdf`) runs before this; `RobotModel` calls both.
"""

from __future__ import annotations

import os
import sys
import tempfile
from typing import Sequence

import pinocchio as pin


class URDFError(ValueError):
    """A URDF that cannot be used: not well-formed, not a <robot>, refused by urdfdom, a mesh it names missing, or
    without the joints and links the scene names.  `RobotModel.from_scene` reports it at the scene's robot entry."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.path = path
        self.reason = reason


class _Fd2:
    """Collects what C++ code (urdfdom) writes on file descriptor 2 while the `with` block runs."""

    def __enter__(self) -> "_Fd2":
        try:
            sys.stderr.flush()
        except Exception:  # pragma: no cover - a closed or odd stderr
            pass
        self.text = ""
        self._tmp = tempfile.TemporaryFile()
        self._saved = os.dup(2)
        os.dup2(self._tmp.fileno(), 2)
        return self

    def __exit__(self, *exc) -> None:
        os.dup2(self._saved, 2)
        os.close(self._saved)
        self._tmp.seek(0)
        self.text = self._tmp.read().decode("utf-8", "replace")
        self._tmp.close()


def _urdfdom_errors(text: str) -> str:
    """The messages of urdfdom's 'Error:' lines, without their 'at line N in model.cpp' continuations."""
    found = [line.split(":", 1)[1].strip() for line in text.splitlines() if line.startswith("Error:")]
    return "; ".join(dict.fromkeys(m for m in found if m))


def load_urdf(urdf: str, package_dirs: Sequence[str]):
    """Pinocchio's model (on a free-flyer root) and collision geometry of a URDF, or a URDFError: the file is
    parsed by Python's XML reader first (`scan_urdf` has refused DTDs and entities), for the position of an XML
    fault; urdfdom's own complaints are collected from stderr and refuse the file even when Pinocchio goes on
    (it drops a collision element it cannot read, leaving a link without collision geometry)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(urdf).getroot()
    except ET.ParseError as exc:
        line, col = exc.position
        reason = str(exc).split(": line ")[0]
        raise URDFError(urdf, f"not well-formed XML at line {line}, column {col + 1} ({reason})") from None
    except OSError as exc:
        raise URDFError(urdf, f"cannot read it: {exc.strerror}") from None
    if root.tag != "robot":
        raise URDFError(urdf, f"its root element is <{root.tag}>, not <robot>")
    try:
        with _Fd2() as noise:
            full = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
            geom = pin.buildGeomFromUrdf(full, urdf, pin.GeometryType.COLLISION, package_dirs=list(package_dirs))
    except (ValueError, RuntimeError) as exc:  # Pinocchio's answer to a URDF it cannot build
        raise URDFError(urdf, _urdfdom_errors(noise.text) or str(exc)) from None
    complaints = _urdfdom_errors(noise.text)
    if complaints:
        raise URDFError(urdf, f"urdfdom could not read all of it: {complaints}")
    return full, geom
