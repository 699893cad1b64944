"""An expert's files: its exported policy and its summary (the returns that normalise scores)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bco import layout
from bco.errors import BcoError
from bco.io.files import read_json, write_json
from bco.io.models import write_model
from bco.models import Model
from bco.types import ExpertReference


def read_reference(path: Path | str) -> ExpertReference:
    """The expert and random returns of an expert summary (expert.json)."""
    data = read_json(path, "expert summary")
    try:
        return ExpertReference(
            float(data["expert_return"]), float(data["random_return"]), data.get("env_id")
        )
    except KeyError as exc:
        raise BcoError(f"{path}: expert summary lacks {exc}") from None


def save_expert(out_dir: Path, model: Model, summary: dict[str, Any]) -> tuple[Path, Path]:
    """policy.safetensors and expert.json in `out_dir`; returns both paths."""
    policy, summary_file = out_dir / layout.EXPERT_POLICY, out_dir / layout.EXPERT_SUMMARY
    write_model(policy, model)
    write_json(summary_file, summary)
    return policy, summary_file
