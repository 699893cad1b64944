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

# Temporary files and folders are named .<target>.bco-<pid>-<random>.tmp beside their target, so
# that a later write into the same folder can tell leftovers (a process killed mid-write) from a
# live writer's: a leftover whose process is gone is removed.
_TMP_MARK = ".bco-"
_TMP_SUFFIX = ".tmp"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _tmp_prefix(path: Path) -> str:
    return f".{path.name}{_TMP_MARK}{os.getpid()}-"


def _is_temporary(path: Path) -> bool:
    return path.name.startswith(".") and _TMP_MARK in path.name and path.name.endswith(_TMP_SUFFIX)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's live process
    return True


def remove_stale_temporaries(path: Path) -> list[Path]:
    """Remove leftovers of earlier, killed writes into `path`'s folder (to any target there);
    returns what was removed."""
    removed = []
    if not path.parent.is_dir():
        return removed
    for candidate in path.parent.glob(f".*{_TMP_MARK}*{_TMP_SUFFIX}"):
        pid_text = candidate.name[: -len(_TMP_SUFFIX)].rsplit(_TMP_MARK, 1)[1].split("-", 1)[0]
        if not pid_text.isdigit() or _alive(int(pid_text)):
            continue
        if candidate.is_dir() and not candidate.is_symlink():
            shutil.rmtree(candidate, ignore_errors=True)
        else:
            candidate.unlink(missing_ok=True)
        removed.append(candidate)
    return removed


def check_output(path: Path | str, *, folder: bool = False, probe: bool = True) -> Path:
    """Refuse an output path that cannot be written, before any work is done.

    A file output must not be an existing folder; no existing ancestor may be a file; the
    nearest existing ancestor must be writable, and (with `probe`) take a temporary file."""
    path = Path(path)
    what = "folder" if folder else "file"
    if _inputs is not None and path.resolve() in _inputs:
        raise BcoError(f"{path}: is also an input of this command; write the output elsewhere")
    if path.is_dir() and not folder:
        raise BcoError(f"{path}: is a folder; give a file path for this output")
    if path.exists() and folder and not path.is_dir():
        raise BcoError(f"{path}: is a file; give a folder path for this output")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise BcoError(f"{path}: cannot create the output {what}: {parent} is a file")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise BcoError(f"{path}: cannot create the output {what}: {parent} is not writable")
            if probe:  # permissions alone do not tell: root passes them on /proc too
                _temporary_beside(path, parent, what).unlink()
            break
    return path


def _temporary_beside(path: Path, parent: Path, what: str = "file") -> Path:
    """A new empty temporary of the tool's naming for `path`, in `parent`; a folder that takes
    no file (/proc, a read-only mount) is one line."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=_tmp_prefix(path), suffix=_TMP_SUFFIX, dir=parent)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise BcoError(f"{path}: cannot create the output {what} in {parent} ({reason})") from None
    os.close(fd)
    return Path(tmp)


def _make_parent(path: Path) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise BcoError(f"{path}: cannot create its folder: a file stands in the way") from None


@contextlib.contextmanager
def atomic_path(path: Path | str) -> Iterator[Path]:
    """Yield a temporary path beside `path`; rename it into place only if the block succeeds.

    The file gets the mode the umask gives (0644 by default), not mkstemp's 0600. A path that is
    itself a staged temporary (`Outputs.staged`) is written directly: its rename is the atomic
    step, and a temporary beside it would not be recognised as its leftover."""
    path = check_output(path, probe=False)  # creating the temporary below is the probe
    if _is_temporary(path):
        yield path
        return
    _make_parent(path)
    remove_stale_temporaries(path)
    tmp_path = _temporary_beside(path, path.parent)
    try:
        os.chmod(tmp_path, 0o666 & ~_umask())
        yield tmp_path
        os.replace(tmp_path, path)
    finally:
        tmp_path.unlink(missing_ok=True)


def _replace_dir(tmp: Path, path: Path) -> None:
    if path.exists():
        old = Path(tempfile.mkdtemp(prefix=_tmp_prefix(path), suffix=_TMP_SUFFIX, dir=path.parent))
        os.replace(path, old / path.name)
        shutil.rmtree(old)
    os.replace(tmp, path)


class Outputs:
    """A stage's outputs, written all or nothing.

    Created before the work: checks every path (so a bad one fails before minutes of compute).
    `staged()` yields a temporary path beside each output; only when the block succeeds are they
    renamed into place, so a failure leaves none of them behind (and no older version is mixed
    with newer ones)."""

    def __init__(self, *files: Path | str, folders: tuple[Path | str, ...] = ()) -> None:
        self.files = [check_output(f) for f in files]
        self.folders = [check_output(f, folder=True) for f in folders]
        paths = [*self.files, *self.folders]
        if len(set(paths)) != len(paths):
            raise BcoError(f"two outputs share one path: {[str(p) for p in paths]}")

    @property
    def paths(self) -> list[Path]:
        return [*self.files, *self.folders]

    @contextlib.contextmanager
    def staged(self) -> Iterator[list[Path]]:
        """Temporary paths in the order of the outputs (files, then folders)."""
        with contextlib.ExitStack() as stack:
            tmps = [stack.enter_context(_staging(p, folder=False)) for p in self.files]
            tmps += [stack.enter_context(_staging(p, folder=True)) for p in self.folders]
            yield tmps
            for tmp, path in zip(tmps, self.paths, strict=True):
                if path in self.folders:
                    _replace_dir(tmp, path)
                else:
                    os.replace(tmp, path)


@contextlib.contextmanager
def _staging(path: Path, *, folder: bool) -> Iterator[Path]:
    """A temporary sibling of `path` (a file, or a folder) removed unless renamed into place."""
    _make_parent(path)
    remove_stale_temporaries(path)
    if folder:
        tmp = Path(tempfile.mkdtemp(prefix=_tmp_prefix(path), suffix=_TMP_SUFFIX, dir=path.parent))
        os.chmod(tmp, 0o777 & ~_umask())
    else:
        tmp = _temporary_beside(path, path.parent)
        os.chmod(tmp, 0o666 & ~_umask())
    try:
        yield tmp
    finally:
        if tmp.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            tmp.unlink(missing_ok=True)


def write_json(path: Path | str, data: dict[str, Any] | list[Any]) -> None:
    """JSON with sorted keys and a final newline, written atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")


def write_text(path: Path | str, text: str) -> None:
    """A text file, written atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _to_read(path: Path | str, what: str, rewritten: bool) -> Path:
    """The path, refused in one line where it is missing (an input's fuller check where it is
    an input, not a file the command writes back)."""
    path = Path(path)
    if rewritten and not path.is_file():
        raise BcoError(f"{path}: {what} file not found")
    if not rewritten:
        require_file(path, what)
    return path


def read_text(path: Path | str, what: str, *, rewritten: bool = False) -> str:
    """A text file's content; `what` names it in the refusal when it is missing. `rewritten`:
    the command reads it to write it back (the README's report section), not as an input."""
    path = _to_read(path, what, rewritten)
    try:
        return path.read_text()
    except UnicodeDecodeError:
        raise BcoError(f"{path}: not a text ({what}) file") from None


def read_json(path: Path | str, what: str = "JSON", *, rewritten: bool = False) -> dict[str, Any]:
    """A JSON object from a file; anything else is refused naming `what` was expected.
    `rewritten`: the command reads it to write it back (a sweep's file), not as an input."""
    path = _to_read(path, what, rewritten)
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


# The files a command has read, while a command runs (`reading_inputs`): an output path among
# them would overwrite the command's own input, and is refused before any work.
_inputs: set[Path] | None = None


@contextlib.contextmanager
def reading_inputs() -> Iterator[None]:
    """Within the block, remember every input file, and refuse outputs that are one of them."""
    global _inputs
    previous, _inputs = _inputs, set()
    try:
        yield
    finally:
        _inputs = previous


def require_file(path: Path | str, what: str) -> Path:
    """The path, if it names an existing file; else a one-line error naming what was expected."""
    path = Path(path)
    if not path.is_file():
        raise BcoError(f"{path}: {what} file not found")
    if _inputs is not None:
        _inputs.add(path.resolve())
    return path


def nearest(folder: Path, name: str, levels: int = 4) -> Path | None:
    """The file `name` in `folder` or one of its first `levels` parents, if any."""
    for candidate in [folder, *list(folder.resolve().parents)[:levels]]:
        if (candidate / name).is_file():
            return candidate / name
    return None


def write_output(path: Path | str, value: Any, name: Path | str) -> None:
    """`value` written to `path` as the suffix of `name` (the file it becomes) says: a figure
    (.png), JSON (.json) or text."""
    suffix = Path(name).suffix
    if suffix == ".png":
        write_png(path, value)
    elif suffix == ".json":
        write_json(path, value)
    else:
        write_text(path, value)


def write_png(path: Path | str, fig: Any) -> None:
    """Save a matplotlib figure as PNG, atomically, and release it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)
