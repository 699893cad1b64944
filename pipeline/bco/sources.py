"""Domains whose demos come from a file (demos.source): which stages of the tool's pipeline they
get, decided by what the file holds (true actions: the audit and the BC baseline; a return:
BCO(alpha)), and what their scores are normalised by (the demonstrator, where the paper's
domains use their expert's summary). bco.pipelines writes them into dvc.yaml."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

SCORED = "${item.scored.args}"
SCORED_FILE = "${item.scored.file}"


@dataclass(frozen=True)
class Source:
    """What an imported domain's demo file (demos.source) holds, which decides its stages."""

    has_actions: bool
    """The true actions: the audit (score-inference) and the BC baseline can run."""
    has_return: bool
    """The demonstrator's return (the file's rewards, or reference.demonstrator_return):
    scores and BCO(alpha)'s judge have a reference."""


def expert_scored(data: str, domain: str) -> tuple[str, str]:
    """Scores against the domain's committed expert summary: its flag, and the file."""
    summary = f"{data}/experts/{domain}/expert.json"
    return f"--expert-summary {summary}", summary


class Scored:
    """Per domain, what its scores are normalised by, as a foreach item (`${item.scored.*}`):
    the expert summary, or for an imported domain its demos (`evaluate --demos`; bco-alpha
    reads its own) and reference.demonstrator_return where written."""

    def __init__(self, imported: dict[str, Source], data: str, with_return: set[str]) -> None:
        self.imported, self.data = imported, data
        self.with_return = with_return
        """The domains whose params write reference.demonstrator_return."""

    def __call__(self, domain: str, path: str, stage: str) -> str:
        return self.of(domain, stage)[0 if path == "scored.args" else 1]

    def of(self, domain: str, stage: str) -> tuple[str, str]:
        if domain not in self.imported:
            return expert_scored(self.data, domain)
        demos = f"{self.data}/{domain}/demos.parquet"
        # bco-alpha reads its own demos' return; neither may fall back on a committed expert
        # of the same environment, which the stage does not depend on
        flags = ["--against demonstrator"] + ([] if "bco-alpha" in stage else [f"--demos {demos}"])
        if domain in self.with_return:
            written = f"${{domains.{domain}.reference.demonstrator_return}}"
            flags.append(f"--demonstrator-return {written}")
        return " ".join(flags), demos

    def for_stage(self, domains: list[str]) -> tuple[str, str]:
        """The template's words: literal where every domain scores against its expert (the
        pipeline of the paper's domains reads as before), item values otherwise."""
        if not any(d in self.imported for d in domains):
            return expert_scored(self.data, "${key}")
        return SCORED, SCORED_FILE


def stage_domains(name: str, domains: list[str], imported: dict[str, Source]) -> list[str]:
    """The domains a stage of the tool runs for: imported domains replace recording by import,
    and run the audit and BC only with true actions, BCO(alpha) only with a reference."""
    if name == "demos":
        return [d for d in domains if d not in imported]
    if name == "import-demos":
        return [d for d in domains if d in imported and imported[d].has_actions]
    if name == IMPORT_STATES:
        return [d for d in domains if d in imported and not imported[d].has_actions]
    if name in ("score-inference", "bc", "evaluate-bc"):
        return [d for d in domains if d not in imported or imported[d].has_actions]
    if name == "bco-alpha":
        return [d for d in domains if d not in imported or imported[d].has_return]
    return domains


IMPORT_STATES = "import-state-demos"
"""The import stage of sources without actions (DVC names one foreach's outputs for all)."""


def state_import(spec: dict[str, Any]) -> dict[str, Any]:
    """The import stage for sources without actions: no withheld file to write."""
    withheld = "data/${key}/demo_actions.withheld.parquet"
    cmd = spec["cmd"].replace(f"--actions-out {withheld}", "")
    comment = "Demonstrations recorded elsewhere (demos.source) without actions, imported."
    outs = [o for o in spec["outs"] if o != withheld]
    return {**spec, "cmd": cmd, "outs": outs, "comment": comment}
