"""The model codec: safetensors weights with bco's description as JSON in the header.

Never pickle: loading a shared model must not be able to run code on the machine that loads it.
Loading checks the header and the tensors against each other and refuses a mismatch.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
from safetensors import SafetensorError, safe_open
from safetensors.numpy import save

from bco import __version__
from bco.envs import EnvInfo
from bco.errors import BcoError
from bco.io.files import atomic_path, require_file
from bco.io.schemas import ModelHeader, validated
from bco.io.tables import SCHEMA_VERSION
from bco.models import (
    FORM_DIRECT,
    FORM_FORWARD,
    INPUT_TRANSITION,
    PRIOR_UNIFORM,
    ROLE_INVERSE_MODEL,
    Architecture,
    Model,
)

MODEL_FORMAT = "bco.model"


def write_model(path: Path | str, m: Model) -> None:
    """Save weights as safetensors; the description lives in the header as JSON."""
    data = model_bytes(m)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def model_sha256(m: Model) -> str:
    """The sha256 the model's file would have: identifies models that exist only in memory."""
    return hashlib.sha256(model_bytes(m)).hexdigest()


def model_bytes(m: Model) -> bytes:
    """The model file's content: safetensors weights with a JSON description in the header."""
    tensors: dict[str, np.ndarray] = {
        "input.mean": m.input_mean.astype(np.float32),
        "input.std": m.input_std.astype(np.float32),
    }
    # Member 0 under the plain names (a single model's file is an ensemble's first member's);
    # the others under members.<k>.
    for k, member in enumerate(m.members()):
        prefix = f"members.{k}." if k else ""
        for i, (w, b) in enumerate(member.layers):
            tensors[f"{prefix}layers.{i}.weight"] = np.ascontiguousarray(w, dtype=np.float32)
            tensors[f"{prefix}layers.{i}.bias"] = np.ascontiguousarray(b, dtype=np.float32)
        if member.log_std is not None:
            tensors[f"{prefix}head.log_std"] = member.log_std.astype(np.float32)
    header = {
        "format": MODEL_FORMAT,
        "schema_version": SCHEMA_VERSION,
        "producer": f"bco {__version__}",
        "role": m.role,
        "env": m.env.to_dict(),
        "architecture": {
            "hidden": list(m.architecture.hidden),
            "activation": m.architecture.activation,
            # written only where it is not the paper's head, so other models keep their bytes
            **({"std_head": m.architecture.std_head} if m.architecture.std_head != "fixed" else {}),
            **({"ensemble": m.architecture.ensemble} if m.architecture.ensemble > 1 else {}),
            **({"form": m.architecture.form} if m.architecture.form != FORM_DIRECT else {}),
            **({"prior": m.architecture.prior} if m.architecture.prior != PRIOR_UNIFORM else {}),
        },
        "input_kind": m.input_kind,
        "input_indices": list(m.input_indices),
        "input_clip": m.input_clip,
        "n_layers": len(m.layers),
        "info": m.info,
    }
    return save(tensors, metadata={"bco": json.dumps(header, sort_keys=True)})


def read_model(path: Path | str, role: str | tuple[str, ...] | None = None) -> Model:
    """Load a model without executing anything from the file; refuse anything else.

    `role` (one or several) is what the command is about to use the model as. The header is
    checked against its declared schema, the tensors against the header: names, shapes (every
    layer's, from the architecture and the spaces) and finiteness."""
    path = require_file(path, "model")
    try:
        with safe_open(str(path), framework="numpy") as f:
            raw = (f.metadata() or {}).get("bco")
            tensors = {k: f.get_tensor(k) for k in f.keys()}  # noqa: SIM118 (safe_open API)
    except (SafetensorError, OSError, ValueError) as exc:
        raise BcoError(
            f"{path}: not a bco model (safetensors) file ({exc}); pickles are never loaded"
        ) from None
    if raw is None:
        raise BcoError(f"{path}: a safetensors file without bco metadata, not a bco model")
    try:
        data = json.loads(raw)
    except json.JSONDecodeError:
        raise BcoError(f"{path}: the model's bco metadata is not valid JSON") from None
    if isinstance(data, dict) and data.get("format") != MODEL_FORMAT:
        raise BcoError(f"{path}: not a bco model (format {data.get('format')!r})")
    header = validated(ModelHeader, data, path, "model metadata")
    arch = header.architecture
    if arch.prior != PRIOR_UNIFORM and (arch.form != FORM_FORWARD or arch.ensemble > 1):
        raise BcoError(f"{path}: only a single forward model can fit an action prior to demos")
    roles = (role,) if isinstance(role, str) else role
    if roles is not None and header.role not in roles:
        wanted = " or ".join(r.replace("_", " ") for r in roles)
        found = header.role.replace("_", " ")
        raise BcoError(f"{path}: expected {_a(wanted)}, found {_a(found)}")

    def weights(prefix: str) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray | None]:
        layers = [
            (
                _tensor(tensors, f"{prefix}layers.{i}.weight", path),
                _tensor(tensors, f"{prefix}layers.{i}.bias", path),
            )
            for i in range(header.n_layers)
        ]
        log_std = f"{prefix}head.log_std"
        return layers, _tensor(tensors, log_std, path) if log_std in tensors else None

    single = Model(
        role=header.role,
        env=EnvInfo.from_dict(data["env"]),
        architecture=Architecture(
            hidden=tuple(header.architecture.hidden),
            activation=header.architecture.activation,
            std_head=header.architecture.std_head,
            form=header.architecture.form,
            prior=header.architecture.prior,
        ),
        input_kind=header.input_kind,
        input_indices=tuple(header.input_indices),
        input_mean=_tensor(tensors, "input.mean", path),
        input_std=_tensor(tensors, "input.std", path),
        layers=[],
        input_clip=data.get("input_clip"),  # as written: the model's bytes survive a rewrite
        info=data.get("info", {}),
    )
    members = []
    for k in range(header.architecture.ensemble):
        layers, log_std = weights(f"members.{k}." if k else "")
        members.append(replace(single, layers=layers, log_std=log_std))
        _check_tensors(members[-1], path, f"members.{k}." if k else "")
    extra = sorted({name.split(".")[1] for name in tensors if name.startswith("members.")})
    if len(extra) != header.architecture.ensemble - 1:
        raise BcoError(
            f"{path}: the header names an ensemble of {header.architecture.ensemble}, the file "
            f"holds {len(extra) + 1} members"
        )
    return Model.ensemble_of(members)


def _a(noun: str) -> str:
    return f"{'an' if noun[:1] in 'aeiou' else 'a'} {noun}"


def _tensor(tensors: dict[str, np.ndarray], name: str, path: Path) -> np.ndarray:
    if name not in tensors:
        raise BcoError(f"{path}: bco model is missing the tensor {name!r}")
    value = tensors[name]
    if not np.isfinite(value).all():
        raise BcoError(f"{path}: tensor {name!r} holds NaN or infinite values")
    return value


def _check_tensors(model: Model, path: Path, prefix: str = "") -> None:
    """Every tensor's shape follows from the architecture and the spaces; nothing else.
    `prefix` names an ensemble member's tensors in messages."""
    space = model.env.action_space
    if model.is_forward and (
        model.role != ROLE_INVERSE_MODEL
        or model.input_kind != INPUT_TRANSITION
        or not space.is_discrete
    ):
        raise BcoError(f"{path}: only an inverse model of discrete actions can be a forward model")
    sizes = [model.network_input_dim, *model.architecture.hidden, model.output_dim]
    expected = {"input.mean": (model.input_dim,), "input.std": (model.input_dim,)}
    for i in range(len(sizes) - 1):
        expected[f"layers.{i}.weight"] = (sizes[i + 1], sizes[i])
        expected[f"layers.{i}.bias"] = (sizes[i + 1],)
    found = {"input.mean": model.input_mean, "input.std": model.input_std}
    for i, (w, b) in enumerate(model.layers):
        found[f"layers.{i}.weight"], found[f"layers.{i}.bias"] = w, b
    if model.is_forward:
        if model.log_std is None:
            raise BcoError(f"{path}: a forward model needs the tensor '{prefix}head.log_std'")
        expected["head.log_std"] = (len(model.input_indices),)
        found["head.log_std"] = model.log_std
    elif model.std_from_input:
        if model.log_std is not None:
            raise BcoError(
                f"{path}: a model with an input-dependent std has a '{prefix}head.log_std'"
            )
    elif not space.is_discrete:
        if model.log_std is None:
            raise BcoError(
                f"{path}: a continuous-action model needs the tensor '{prefix}head.log_std'"
            )
        expected["head.log_std"] = (space.dim,)
        found["head.log_std"] = model.log_std
    elif model.log_std is not None:
        raise BcoError(f"{path}: a discrete-action model has a '{prefix}head.log_std' tensor")
    for name, shape in expected.items():
        if tuple(found[name].shape) != shape:
            raise BcoError(
                f"{path}: tensor {prefix + name!r} has shape {tuple(found[name].shape)}, but the "
                f"architecture and spaces in its header need {shape}"
            )
    if not (model.input_std > 0).all():
        raise BcoError(f"{path}: normalisation input.std has values <= 0")
