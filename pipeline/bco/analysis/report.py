"""Results from the committed metrics: every method's normalized score and interaction counts,
the paper's Table 1 layout for BCO(alpha), seed sweeps, and the data behind the figures."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from bco import methods
from bco.analysis.sweeps import aggregate_sweep
from bco.methods import EVALUATED
from bco.types import REFERENCE_EXPERT, DomainMetrics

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
# The paper's claim checked against our curves: GAIL and FEM need at least this many times
# BCO(0)'s interactions to reach BCO(0)'s performance.
PAPER_INTERACTION_RATIO = 40
TOOL_BCO_ALPHA = "bco_alpha.json"  # the pipeline's BCO(alpha) run, bco-alpha@<domain>


@dataclass
class MethodResult:
    """One method's final evaluation on one domain, with its interaction counts."""

    method: str
    normalized_score: float
    stderr_score: float  # standard error over evaluation episodes, normalized
    episodes: int
    demo_episodes: int | None
    pre_demo_interactions: int
    post_demo_interactions: int
    evaluation_interactions: int = 0
    curve: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class DomainResults:
    domain: str
    env_id: str
    expert_return: float
    random_return: float
    methods: dict[str, MethodResult]
    bco_alpha: list[dict[str, Any]]
    sweep: list[dict[str, Any]]  # aggregated rows: method, demos, seeds, mean, interval
    tool_bco_alpha: dict[str, Any] | None = None  # the pipeline's own BCO(alpha) run
    reference: str = REFERENCE_EXPERT
    """What 1 is: the expert (expert_return), or the demonstrator, whose return expert_return
    then holds (a domain imported without a bco expert)."""

    def swept(self, method: str, demos: int | None, alpha: float | None = None) -> dict | None:
        """The sweep's aggregate of `method` at `demos` (and `alpha`), if it was swept."""
        for row in self.sweep:
            if (row["method"], row["demos"], row.get("alpha")) == (method, demos, alpha):
                return row
        return None


def _ranked(names: list[str]) -> list[str]:
    rank = {name: i for i, name in enumerate(PAPER_ORDER)}
    return sorted(names, key=lambda n: (rank.get(n, len(rank)), n))


def collect(
    tree: dict[str, DomainMetrics], demos_used: dict[str, int] | None = None
) -> dict[str, DomainResults]:
    """Every domain that has a BCO(0) evaluation, with whatever else was run.

    `demos_used` (params.yaml's `demos.used` per domain) is BCO(0)'s demo count, which its
    metrics do not record."""
    out: dict[str, DomainResults] = {}
    for name, dm in tree.items():
        bco0 = dm.files.get(methods.BCO0.evaluation_metrics)
        if bco0 is None or bco0.get("normalized_score") is None:
            continue  # no evaluation, or raw returns only (no expert, no demonstrator return)
        reference = bco0.get("reference", REFERENCE_EXPERT)
        top = (
            bco0["expert_return"] if reference == REFERENCE_EXPERT else bco0["demonstrator_return"]
        )
        span = top - bco0["random_return"]
        results = {}
        for method in EVALUATED.values():
            result = _method_result(dm, method, span, (demos_used or {}).get(name))
            if result is not None:
                results[method.name] = result
        out[name] = DomainResults(
            domain=name,
            env_id=bco0["env_id"],
            expert_return=float(top),
            random_return=float(bco0["random_return"]),
            reference=reference,
            methods=results,
            bco_alpha=dm.bco_alpha,
            sweep=aggregate_sweep(dm.sweep_runs),
            tool_bco_alpha=dm.files.get(TOOL_BCO_ALPHA),
        )
    return {name: out[name] for name in _ranked(list(out))}


def _method_result(
    dm: DomainMetrics, method: methods.Method, span: float, bco0_demos: int | None
) -> MethodResult | None:
    ev = dm.files.get(method.evaluation_metrics)
    if ev is None or ev.get("normalized_score") is None:
        return None
    train = dm.files.get(method.training_metrics or "") or {}
    curve = (dm.files.get(f"{method.name}.curve.json") or {}).get("curve", [])
    if method is methods.BCO0:
        pre, post, demos = int(train.get("transitions", 0)), 0, bco0_demos
        evaluation = 0
    else:
        pre = int(train.get("pre_demo_interactions", 0))
        post = int(train.get("post_demo_interactions", 0))
        demos = train.get("demo_episodes")
        evaluation = int(train.get("evaluation_interactions", 0))
    return MethodResult(
        method=method.name,
        normalized_score=float(ev["normalized_score"]),
        stderr_score=float(ev["stderr_return"]) / span,
        episodes=int(ev["episodes"]),
        demo_episodes=demos,
        pre_demo_interactions=pre,
        post_demo_interactions=post,
        evaluation_interactions=evaluation,
        curve=curve,
    )


def interactions_to_reach(curve: list[dict[str, Any]], score: float) -> int | None:
    """Post-demo interactions at the first curve point scoring at least `score`."""
    for point in curve:
        if point["normalized_score"] >= score:
            return int(point["post_demo_interactions"])
    return None


def _over_seeds(row: dict[str, Any] | None) -> tuple[str, str]:
    """'mean [low, high]' and the seed count of a sweep aggregate ('no sweep' without one)."""
    if row is None:
        return "no sweep", "-"
    return f"**{row['mean']:.3f}** [{row['ci_low']:.3f}, {row['ci_high']:.3f}]", str(row["seeds"])


def results_markdown(results: dict[str, DomainResults]) -> str:
    """Every method's score per domain as the seed sweep's aggregate, with this run (the
    pipeline's seed 0) beside it; the expert's and random returns, interaction counts."""
    out = [
        "| domain | expert return | random return | method | actions? "
        "| normalized score over seeds: mean [95% CI] | seeds | this run | demos | pre-demo "
        "| post-demo | evaluation |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results.values():
        marked = "" if r.reference == REFERENCE_EXPERT else " (demonstrator)"
        head = f"| {r.env_id} | {r.expert_return:.2f}{marked} | {r.random_return:.2f} "
        for name, m in r.methods.items():
            method = EVALUATED[name]
            aggregate, seeds = _over_seeds(r.swept(name, m.demo_episodes))
            out.append(
                f"{head}| {method.label} | {'yes' if method.uses_true_actions else 'no'} "
                f"| {aggregate} | {seeds} | {m.normalized_score:.3f} ± {m.stderr_score:.3f} "
                f"| {m.demo_episodes if m.demo_episodes is not None else '-'} "
                f"| {m.pre_demo_interactions:,} | {m.post_demo_interactions:,} "
                f"| {m.evaluation_interactions:,} |"
            )
        run = r.tool_bco_alpha
        if run is not None:
            alpha, demos = float(run["alpha"]), int(run["demo_episodes"])
            aggregate, seeds = _over_seeds(r.swept("bco_alpha", demos, alpha))
            span = r.expert_return - r.random_return
            out.append(
                f"{head}| BCO(alpha={alpha:g}) | no | {aggregate} | {seeds} "
                f"| {run['normalized_score']:.3f} ± {run['stderr_return'] / span:.3f} | {demos} "
                f"| {run['pre_demo_interactions']:,} | {run['post_demo_interactions']:,} "
                f"| {run['evaluation_interactions']:,} |"
            )
    out.append(
        "\nNormalized scores: random 0, expert 1. Over seeds: the mean of the seed sweep's runs "
        "(data/sweeps, `bco sweep`) at the pipeline's demo count, with a 95% percentile-"
        "bootstrap interval over seeds. This run: the pipeline's own run (seed 0, `dvc repro`, "
        "data/<domain>/metrics), ± the standard error over its evaluation episodes; its "
        "interaction counts are in the last columns (evaluation: learning-curve points and "
        "BCO(alpha)'s judging episodes, counted apart from the post-demonstration ones). One "
        "run moves with the CPU's float rounding (docs/results.md: Results on another "
        "machine); the aggregates are the results.\n"
    )
    if any(r.reference != REFERENCE_EXPERT for r in results.values()):
        out.append(
            "Domains marked (demonstrator) have no bco expert: their scores are the share of the "
            "demonstrator's return, (R - R_random) / (R_demo - R_random), the random policy "
            "measured from the evaluation's start states.\n"
        )
    return "\n".join(out)


def interaction_markdown(results: dict[str, DomainResults]) -> str:
    """The paper's claim: interactions GAIL / FEM / GAIfO need to reach BCO(0)'s score."""
    out = [
        "| domain | BCO(0) score | BCO(0) interactions (pre-demo) | method | reaches it after "
        "| ratio to BCO(0) | best curve score within budget | untrained generator |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in results.values():
        bco0 = r.methods.get("bco0")
        if bco0 is None:
            continue
        for name in methods.ADVERSARIAL:
            m = r.methods.get(name)
            if m is None or not m.curve:
                continue
            reach = interactions_to_reach(m.curve, bco0.normalized_score)
            pre = max(bco0.pre_demo_interactions, 1)
            budget = m.post_demo_interactions
            when = f"{reach:,}" if reach is not None else f"not within {budget:,}"
            ratio = f"{reach / pre:.1f}x" if reach is not None else f"> {budget / pre:.1f}x"
            best = max(p["normalized_score"] for p in m.curve)
            out.append(
                f"| {r.env_id} | {bco0.normalized_score:.3f} | {bco0.pre_demo_interactions:,} "
                f"| {EVALUATED[name].label} | {when} | {ratio} | {best:.3f} "
                f"| {m.curve[0]['normalized_score']:.3f} |"
            )
    out.append(
        f"\nThe paper: GAIL and FEM need at least {PAPER_INTERACTION_RATIO} times more "
        "interactions than BCO(0) for the same performance. Curve points are scored on "
        "few episodes (paper/params.yaml `adversarial`, `eval_episodes`), so first crossings "
        "are noisy. "
        "The untrained generator (near-zero actions, deterministic) is the curve's first point: "
        "where doing nothing scores well (Reacher, Ant), normalized scores say less.\n"
    )
    return "\n".join(out)


def sweep_markdown(results: dict[str, DomainResults]) -> str:
    """Seed sweeps: mean with its 95% interval and standard error over seeds, per method and
    demo count; then the inverse model's uncertainty-error rank correlation across seeds."""
    out = [
        "| domain | method | demos | seeds | mean [95% CI] | ± s.e. | post-demo (mean) |",
        "|---|---|---|---|---|---|---|",
    ]
    ranks = [
        "| domain | demos | seeds | median Spearman [95% CI] | seeds below 0.3 |",
        "|---|---|---|---|---|",
    ]
    for r in results.values():
        for row in r.sweep:
            post = row.get("mean_post_demo_interactions")
            out.append(
                f"| {r.env_id} | {_swept_label(row)} | {row['demos']} | {row['seeds']} "
                f"| {row['mean']:.3f} [{row['ci_low']:.3f}, {row['ci_high']:.3f}] "
                f"| {row['stderr']:.3f} | {f'{post:,.0f}' if post else '-'} |"
            )
            rank = row.get("uncertainty_error_spearman")
            if rank is not None and row["method"] == "bco0":
                ranks.append(
                    f"| {r.env_id} | {row['demos']} | {rank['seeds']} | {rank['median']:.2f} "
                    f"[{rank['ci_low']:.2f}, {rank['ci_high']:.2f}] | {rank['below_0.3']} |"
                )
    if len(out) == 2:
        return ""
    text = "\n".join(out) + "\n"
    if len(ranks) > 2:
        text += (
            "\nHow well the inverse model's uncertainty ranks its errors on the demos (BCO(0) "
            "cells: Spearman's rank correlation of uncertainty with the actual error, per "
            "seed; a discrete model's uncertainty is 1 - its confidence, a continuous one's the "
            "predicted std):\n\n" + "\n".join(ranks) + "\n"
        )
    return text


def _swept_label(row: dict[str, Any]) -> str:
    if row.get("alpha") is not None:
        return f"BCO(alpha={row['alpha']:g})"
    return methods.label(row["method"])


def plot_rows(results: dict[str, DomainResults]) -> dict[str, list[dict[str, Any]]]:
    """Flat tables for DVC plots (and the PNG figures): by demo count, by interactions."""
    by_demos: list[dict[str, Any]] = []
    by_interactions: list[dict[str, Any]] = []
    for r in results.values():
        swept = {(row["method"], row["demos"]) for row in r.sweep}
        for row in r.sweep:
            name = row["method"] if row.get("alpha") is None else f"bco_alpha{row['alpha']:g}"
            by_demos.append(
                {
                    "domain": r.domain,
                    "method": name,
                    "demos": row["demos"],
                    "normalized_score": row["mean"],
                    "stderr": row["stderr"],
                    "seeds": row["seeds"],
                }
            )
        for name, m in r.methods.items():
            demos = m.demo_episodes
            if demos is not None and (name, demos) not in swept:
                by_demos.append(
                    {
                        "domain": r.domain,
                        "method": name,
                        "demos": demos,
                        "normalized_score": m.normalized_score,
                        "stderr": m.stderr_score,
                        "seeds": 1,
                    }
                )
            for p in m.curve:
                by_interactions.append(
                    {
                        "domain": r.domain,
                        "method": name,
                        "demos": demos,
                        "post_demo_interactions": p["post_demo_interactions"],
                        "normalized_score": p["normalized_score"],
                    }
                )
        for run in r.bco_alpha:
            by_interactions.append(
                {
                    "domain": r.domain,
                    "method": f"bco_alpha{run['alpha']:g}",
                    "demos": int(run["demo_episodes"]),
                    "post_demo_interactions": run["post_demo_interactions"],
                    "normalized_score": run["normalized_score"],
                }
            )
    return {"by_demos": by_demos, "by_interactions": by_interactions}


def bco0_demo_count(r: DomainResults) -> int | None:
    """How many demo trajectories BCO(0) (and the baselines) used on this domain."""
    bco0 = r.methods.get("bco0")
    return bco0.demo_episodes if bco0 is not None else None


def table1_markdown(tree: dict[str, DomainMetrics]) -> str:
    """Table 1 with our measurements beside the paper's, one table per domain."""
    out: list[str] = []
    for domain in _ranked([name for name, dm in tree.items() if dm.bco_alpha]):
        runs = tree[domain].bco_alpha
        alphas = sorted({float(r["alpha"]) for r in runs})
        pre = runs[0]["pre_demo_interactions"]
        paper = PAPER_TABLE1.get(domain, {})
        out.append(
            f"**{runs[0]['env_id']}** (pre-demo interactions: ours {pre}, paper "
            f"{PAPER_PRE_DEMO.get(domain, 'n/a')})\n"
        )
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
                    f"({r['post_demo_interactions_to_best']:,} to best{paper_part}); "
                    f"total {total_interactions(r):,} "
                )
            out.append("|" + "|".join(cells) + "|")
        episodes = runs[0]["episodes"]
        evaluation = sum(int(r["evaluation_interactions"]) for r in runs)
        judges = sorted({str(r.get("judge", "fresh")) for r in runs})
        out.append(
            f"\nOne seed (seed 0) per cell; the seed sweeps above are the aggregates. Scores: best "
            f"policy of each run, normalized, {episodes} evaluation episodes. "
            "Interactions: post-demonstration, ours (to the best iteration; the paper's mean, "
            "which counts these alone); total: every interaction that chose the policy, "
            "pre-demo + post-demo + the episodes judging each iteration "
            f"({evaluation:,} judging interactions over these {len(runs)} runs; "
            f"judge: {', '.join(judges)} start states).\n"
        )
    return "\n".join(out)


def total_interactions(run: dict[str, Any]) -> int:
    """Pre-demo + post-demo + judging interactions of a BCO(alpha) run (older metrics files
    lack the field)."""
    if "total_interactions" in run:
        return int(run["total_interactions"])
    return sum(
        int(run[k])
        for k in ("pre_demo_interactions", "post_demo_interactions", "evaluation_interactions")
    )


def report_markdown(results: dict[str, DomainResults], table1: str) -> str:
    """The whole report: every method, the interaction claim, sweeps and Table 1."""
    sections = []
    if results:
        sections += ["## Every method, default params\n", results_markdown(results)]
        sections += ["## Interactions to reach BCO(0)'s score\n", interaction_markdown(results)]
        sweep = sweep_markdown(results)
        if sweep:
            sections += ["## Seed sweeps\n", sweep]
    if table1:
        sections += ["## BCO(alpha): Table 1\n", table1]
    return "\n".join(sections)
