"""Results tables from the committed metrics: the paper's Table 1 layout for BCO(alpha)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bco import artifacts

# Torabi et al. 2018, Table 1: mean post-demonstration interactions per (demo count, alpha).
PAPER_TABLE1: dict[str, dict[int, dict[float, int]]] = {
    "mountaincar": {
        1: {0.002: 6825, 0.004: 23475, 0.01: 28950},
        4: {0.002: 8387, 0.004: 12000, 0.01: 31200},
        7: {0.002: 6300, 0.004: 23100, 0.01: 122200},
        10: {0.002: 45462, 0.004: 61450, 0.01: 88600},
    },
    "reacher": {
        1: {0.002: 210052, 0.004: 358736, 0.01: 912368},
        5: {0.002: 270500, 0.004: 486578, 0.01: 1837500},
        10: {0.002: 221421, 0.004: 569736, 0.01: 1055921},
        15: {0.002: 509289, 0.004: 852210, 0.01: 1859210},
    },
    "ant": {
        5: {0.002: 602500, 0.004: 1270000, 0.01: 3362500},
        10: {0.002: 940000, 0.004: 2075000, 0.01: 5000000},
        15: {0.002: 1387500, 0.004: 2855000, 0.01: 7325000},
        20: {0.002: 1925000, 0.004: 4055000, 0.01: 9687500},
    },
}
PAPER_PRE_DEMO = {"mountaincar": 2000, "reacher": 5000, "ant": 500_000}
PAPER_ORDER = ["cartpole", "mountaincar", "reacher", "ant"]


def load_bco_alpha_runs(data: Path) -> dict[str, list[dict[str, Any]]]:
    """Every BCO(alpha) metrics file under data/<domain>/metrics/bco_alpha/, by domain."""
    runs: dict[str, list[dict[str, Any]]] = {}
    for path in sorted(data.glob("*/metrics/bco_alpha/*.json")):
        if path.name.endswith(".iterations.json"):
            continue
        runs.setdefault(path.parents[2].name, []).append(artifacts.read_json(path, "metrics"))
    rank = {name: i for i, name in enumerate(PAPER_ORDER)}
    return dict(sorted(runs.items(), key=lambda kv: (rank.get(kv[0], len(rank)), kv[0])))


def table1_markdown(data: Path) -> str:
    """Table 1 with our measurements beside the paper's, one table per domain."""
    out: list[str] = []
    for domain, runs in load_bco_alpha_runs(data).items():
        alphas = sorted({float(r["alpha"]) for r in runs})
        pre = runs[0]["pre_demo_interactions"]
        paper = PAPER_TABLE1.get(domain, {})
        out.append(f"**{runs[0]['env_id']}** (pre-demo interactions: ours {pre}, paper "
                   f"{PAPER_PRE_DEMO.get(domain, 'n/a')})\n")  # fmt: skip
        header = "| demos | BCO(0) |" + "".join(f" alpha={a:g} |" for a in alphas)
        out += [header, "|---|---|" + "---|" * len(alphas)]
        by_cell = {(int(r["demo_episodes"]), float(r["alpha"])): r for r in runs}
        for d in sorted({k[0] for k in by_cell}):
            first = next(r for (dd, _), r in by_cell.items() if dd == d)
            cells = [f" {d} ", f" {first['bco0_normalized_score']:.3f} "]
            for a in alphas:
                r = by_cell.get((d, a))
                if r is None:
                    cells.append(" - ")
                    continue
                theirs = paper.get(d, {}).get(a)
                paper_part = f"; paper {theirs:,}" if theirs is not None else ""
                cells.append(
                    f" **{r['normalized_score']:.3f}** with {r['post_demo_interactions']:,} "
                    f"({r['post_demo_interactions_to_best']:,} to best{paper_part}) "
                )
            out.append("|" + "|".join(cells) + "|")
        episodes = runs[0]["episodes"]
        evaluation = sum(int(r["evaluation_interactions"]) for r in runs)
        out.append(
            f"\nScores: best policy of each run, normalized, {episodes} evaluation episodes; "
            f"interactions: post-demonstration, ours (to the best iteration; the paper's mean). "
            f"Judging iterations took {evaluation:,} further evaluation interactions over these "
            f"{len(runs)} runs.\n"
        )
    return "\n".join(out)
