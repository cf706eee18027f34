"""Small JSON helpers shared by the file formats (workspaces, scenarios, plans)."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["read_json", "write_json_atomic"]


def read_json(path: str | os.PathLike, kind: str, version: int) -> dict[str, Any]:
    """Read a JSON object written by :func:`write_json_atomic` with ``format == kind``.

    Raises ``ValueError`` naming the file and the problem for malformed content.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not valid UTF-8 JSON ({exc})") from exc
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a JSON object at the top level")
    if data.get("format") != kind:
        raise ValueError(f"{path}: expected format {kind!r}, found {data.get('format')!r}")
    if type(data.get("version")) is not int or data["version"] != version:
        raise ValueError(f"{path}: unsupported {kind} version {data.get('version')!r}")
    return data


def write_json_atomic(path: str | os.PathLike, kind: str, version: int, body: dict) -> None:
    """Write ``{"format": kind, "version": version, **body}`` atomically (temp + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"format": kind, "version": version, **body}
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o644)
        with os.fdopen(fd, "w") as fh:
            json.dump(payload, fh)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
