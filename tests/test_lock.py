"""requirements.lock is what set-up installs: it agrees with pyproject.toml, pins exactly the
libraries whose private API the code uses, and is what this environment has installed."""

from __future__ import annotations

import importlib.metadata
import re
import tomllib

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

from .conftest import REPO

# torch is installed before the lock (scripts/setup.sh): a CPU build where there is none yet.
APART = {"torch"}
PRIVATE_API = {"stable-baselines3", "sb3-contrib"}  # baselines/generator.py, experts.py


def _lock() -> dict[str, Version]:
    text = (REPO / "requirements.lock").read_text()
    pins = re.findall(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s\\]+)", text, flags=re.MULTILINE)
    return {canonicalize_name(name): Version(version) for name, version in pins}


def _declared() -> list[Requirement]:
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    extras = [r for group in project["optional-dependencies"].values() for r in group]
    return [Requirement(r) for r in [*project["dependencies"], *extras]]


def test_the_lock_satisfies_every_declared_requirement():
    lock = _lock()
    for req in _declared():
        name = canonicalize_name(req.name)
        if name in APART:
            assert name not in lock
            continue
        assert name in lock, f"{req.name} is declared but not locked: run `make lock`"
        assert req.specifier.contains(lock[name], prereleases=True), (
            f"{req} is not met by the lock's {lock[name]}: run `make lock`"
        )


def test_private_api_users_are_pinned_exactly():
    declared = {canonicalize_name(r.name): r for r in _declared()}
    for name in PRIVATE_API:
        (spec,) = declared[name].specifier
        assert spec.operator == "==", f"{name} must be pinned exactly in pyproject.toml"


def test_this_environment_has_exactly_the_locked_versions():
    """Set-up installs from the lock; a drifted environment is named here (rerun set-up)."""
    drifted = {}
    for name, version in _lock().items():
        try:
            installed = Version(importlib.metadata.version(name))
        except importlib.metadata.PackageNotFoundError:
            drifted[name] = "not installed"
            continue
        if installed != version:
            drifted[name] = f"{installed} (locked {version})"
    assert not drifted, f"not the locked versions, rerun `make setup`: {drifted}"


def test_torch_is_pinned_apart_and_the_lock_holds_no_cuda_build():
    """requirements-torch.txt pins the release set-up installs first and the lock is resolved
    against; the installed torch (a user's own build is kept) meets pyproject; the lock was
    resolved against the CPU build, so it holds none of the CUDA build's packages."""
    (pin,) = [
        Requirement(line)
        for line in (REPO / "requirements-torch.txt").read_text().splitlines()
        if line.strip() and not line.startswith("#")
    ]
    (declared,) = [r for r in _declared() if canonicalize_name(r.name) == "torch"]
    (exact,) = pin.specifier
    assert pin.name == "torch" and exact.operator == "=="
    assert declared.specifier.contains(exact.version)
    installed = Version(importlib.metadata.version("torch")).base_version
    assert declared.specifier.contains(installed)
    assert not [n for n in _lock() if n.startswith(("nvidia-", "cuda-", "triton"))]
