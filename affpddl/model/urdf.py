"""The URDF pre-scan: a robot file with a DTD or entity declarations is refused before any XML parser reads it.

The scene compiler (affpddl.model.scene) calls it on a `:urdf` entry; the robot model (affpddl.semattach.kinematics)
calls it again before loading the file.  It reads bytes only: no geometry library is imported here.
"""

from __future__ import annotations

import re
from pathlib import Path

from affpddl.diagnostics import Diagnostic, DiagnosticError, Severity, Source, Span

_PROLOG = re.compile(rb"<!--.*?-->|<\?.*?\?>|<!(?P<decl>DOCTYPE|ENTITY)\b|<[A-Za-z_:]", re.DOTALL | re.IGNORECASE)


def scan_urdf(path: str | Path) -> None:
    """Refuse a URDF that declares a DTD or entities, before any XML parser sees it.

    Entity declarations are the way to a "billion laughs" file (a few hundred bytes that expand to
    gigabytes); a URDF never needs them.  Only the prolog is read for them (a DOCTYPE must come before
    the root element).  A `DiagnosticError` at FILE:LINE:COL of the declaration (or naming the file,
    when it cannot be read) says what is wrong."""
    name = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise DiagnosticError([Diagnostic.at_file(name, f"cannot read the URDF file: {exc.strerror}")]) from None
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):  # UTF-16, with its byte order mark
        data = data.decode("utf-16", "replace").encode("utf-8")
    for match in _PROLOG.finditer(data):
        if match.group("decl") is None:
            if match.group().startswith((b"<!--", b"<?")):
                continue
            return  # the root element: no DOCTYPE before it
        before = data[: match.start()].decode("utf-8", "replace")
        line = before.count("\n") + 1
        col = len(before) - (before.rfind("\n") + 1) + 1
        source = Source(name, data.decode("utf-8", "replace"))
        what = match.group("decl").decode().upper()
        raise DiagnosticError([Diagnostic(
            Severity.ERROR, Span(source, line, col, line, col + len(match.group())),
            f"this URDF file has a <!{what} ...> declaration; affpddl reads no DTD or entity declarations in a "
            f"URDF (entities can expand without bound, as in a 'billion laughs' file): remove it",
        )])
