"""File utilities every writer and reader shares: atomic writes, JSON, hashes, lookups.

Every write goes to a temporary file beside its target that is renamed into place only when the
write succeeded, so a failed stage leaves no partial artifact behind.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from bco.errors import BcoError


@contextlib.contextmanager
def atomic_path(path: Path | str) -> Iterator[Path]:
    """Yield a temporary path beside `path`; rename it into place only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    finally:
        tmp_path.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_dir(path: Path | str) -> Iterator[Path]:
    """Yield a temporary folder beside `path`; it replaces `path` only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    try:
        yield tmp
        if path.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".old", dir=path.parent))
            os.replace(path, old / path.name)
            shutil.rmtree(old)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)


def write_json(path: Path | str, data: dict[str, Any] | list[Any]) -> None:
    """JSON with sorted keys and a final newline, written atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")


def write_text(path: Path | str, text: str) -> None:
    """A text file, written atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def read_text(path: Path | str, what: str) -> str:
    return require_file(path, what).read_text()


def read_json(path: Path | str, what: str = "JSON") -> dict[str, Any]:
    """A JSON object from a file; anything else is refused naming `what` was expected."""
    path = require_file(path, what)
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise BcoError(f"{path}: not a valid {what} file ({exc})") from None
    if not isinstance(data, dict):
        raise BcoError(f"{path}: expected a JSON object in the {what} file")
    return data


def file_sha256(path: Path | str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def require_file(path: Path | str, what: str) -> Path:
    """The path, if it names an existing file; else a one-line error naming what was expected."""
    path = Path(path)
    if not path.is_file():
        raise BcoError(f"{path}: {what} file not found")
    return path


def nearest(folder: Path, name: str, levels: int = 4) -> Path | None:
    """The file `name` in `folder` or one of its first `levels` parents, if any."""
    for candidate in [folder, *list(folder.resolve().parents)[:levels]]:
        if (candidate / name).is_file():
            return candidate / name
    return None


def write_png(path: Path | str, fig: Any) -> None:
    """Save a matplotlib figure as PNG, atomically, and release it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)
