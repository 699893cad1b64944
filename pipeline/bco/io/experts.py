"""An expert's summary file (expert.json): the returns that normalise scores."""

from __future__ import annotations

from pathlib import Path

from bco.io.files import read_json
from bco.io.schemas import ExpertSummary, validated
from bco.types import ExpertReference


def read_reference(path: Path | str) -> ExpertReference:
    """The expert and random returns of an expert summary (expert.json), and its environment."""
    summary = validated(ExpertSummary, read_json(path, "expert summary"), path, "expert summary")
    return ExpertReference(summary.expert_return, summary.random_return, summary.env_id)
