"""The model codec: safetensors weights with bco's description as JSON in the header.

Never pickle: loading a shared model must not be able to run code on the machine that loads it.
Loading checks the header and the tensors against each other and refuses a mismatch.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
from safetensors import SafetensorError, safe_open
from safetensors.numpy import save

from bco import __version__
from bco.envs import EnvInfo
from bco.errors import BcoError
from bco.io.files import atomic_path, require_file
from bco.io.tables import SCHEMA_VERSION
from bco.models import Architecture, Model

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
    for i, (w, b) in enumerate(m.layers):
        tensors[f"layers.{i}.weight"] = np.ascontiguousarray(w, dtype=np.float32)
        tensors[f"layers.{i}.bias"] = np.ascontiguousarray(b, dtype=np.float32)
    if m.log_std is not None:
        tensors["head.log_std"] = m.log_std.astype(np.float32)
    header = {
        "format": MODEL_FORMAT,
        "schema_version": SCHEMA_VERSION,
        "producer": f"bco {__version__}",
        "role": m.role,
        "env": m.env.to_dict(),
        "architecture": {
            "hidden": list(m.architecture.hidden),
            "activation": m.architecture.activation,
        },
        "input_kind": m.input_kind,
        "input_indices": list(m.input_indices),
        "input_clip": m.input_clip,
        "n_layers": len(m.layers),
        "info": m.info,
    }
    return save(tensors, metadata={"bco": json.dumps(header, sort_keys=True)})


def read_model(path: Path | str, role: str | None = None) -> Model:
    """Load a model without executing anything from the file; refuse anything else."""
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
    header = json.loads(raw)
    if header.get("format") != MODEL_FORMAT:
        raise BcoError(f"{path}: not a bco model (format {header.get('format')!r})")
    if role is not None and header["role"] != role:
        raise BcoError(f"{path}: expected a {role.replace('_', ' ')}, found a {header['role']}")
    try:
        layers = [
            (tensors[f"layers.{i}.weight"], tensors[f"layers.{i}.bias"])
            for i in range(int(header["n_layers"]))
        ]
        model = Model(
            role=header["role"],
            env=EnvInfo.from_dict(header["env"]),
            architecture=Architecture(
                hidden=tuple(header["architecture"]["hidden"]),
                activation=header["architecture"]["activation"],
            ),
            input_kind=header["input_kind"],
            input_indices=tuple(int(i) for i in header["input_indices"]),
            input_mean=tensors["input.mean"],
            input_std=tensors["input.std"],
            layers=layers,
            log_std=tensors.get("head.log_std"),
            input_clip=header.get("input_clip"),
            info=header.get("info", {}),
        )
    except KeyError as exc:
        raise BcoError(f"{path}: bco model is missing {exc}") from None
    if model.layers[0][0].shape[1] != model.input_dim:
        raise BcoError(f"{path}: first layer does not match the declared input features")
    bad = [i for i in model.input_indices if not 0 <= i < model.env.obs_dim]
    if bad:
        raise BcoError(
            f"{path}: agent-specific indices {bad} do not exist in its "
            f"{model.env.obs_dim}-dim observation"
        )
    n_in = model.input_dim
    for name, value in (("input.mean", model.input_mean), ("input.std", model.input_std)):
        if value.shape != (n_in,):
            raise BcoError(f"{path}: normalisation {name} has shape {value.shape}, not ({n_in},)")
        if not np.isfinite(value).all():
            raise BcoError(f"{path}: normalisation {name} holds NaN or infinite values")
    if not (model.input_std > 0).all():
        raise BcoError(f"{path}: normalisation input.std has values <= 0")
    return model
