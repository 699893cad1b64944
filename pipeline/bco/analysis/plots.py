"""Figures as matplotlib objects (`bco.io.write_png` saves them). matplotlib is imported only
here, and only when drawing."""

from __future__ import annotations

from typing import Any

from bco import methods
from bco.methods import EVALUATED

Figure = Any  # matplotlib.figure.Figure, imported lazily


def audit_figure(report: dict[str, Any]) -> Figure:
    """Confidence histogram and per-episode confidence (and accuracy or error, if known)."""
    plt = _pyplot()
    groups = report.get("error_by_uncertainty")
    fig, axes = plt.subplots(1, 3 if groups else 2, figsize=(16.5 if groups else 11, 4))
    left, right = axes[0], axes[1]
    hist = report["confidence"]["histogram"]
    edges, counts = hist["edges"], hist["counts"]
    left.bar(edges[:-1], counts, width=edges[1] - edges[0], align="edge", edgecolor="black")
    left.set_xlabel("confidence of the inferred action")
    left.set_ylabel("demo transitions")
    left.set_title(f"{report['env_id']}, BCO iteration {report['bco_iteration']}")

    episodes = report["episodes"]
    x = [e["episode_index"] for e in episodes]
    right.plot(x, [e["mean_confidence"] for e in episodes], "o-", label="mean confidence")
    for key, label in (("accuracy", "accuracy vs true actions"), ("mae", "mean abs. error")):
        if episodes and key in episodes[0]:
            right.plot(x, [e[key] for e in episodes], "s--", label=label)
    right.set_xlabel("demo episode")
    right.legend()
    right.set_title("per episode")
    if groups:
        _uncertainty_panel(axes[2], groups, report)
    return fig


def _uncertainty_panel(ax: Any, groups: list[dict[str, Any]], report: dict[str, Any]) -> None:
    """Mean error against mean uncertainty, per tenth of the transitions by uncertainty."""
    ax.plot([g["mean_uncertainty"] for g in groups], [g["mean_error"] for g in groups], "o-")
    discrete = "accuracy" in report.get("score", {})
    ax.set_xlabel("uncertainty, per tenth of the transitions")
    ax.set_ylabel("share of wrong labels" if discrete else "mean absolute error")
    rho = report.get("score", {}).get("uncertainty_error_spearman")
    shown = f" (Spearman {rho:.2f})" if rho is not None else ""
    ax.set_title(f"error against uncertainty{shown}")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    return plt


def _grid(n: int) -> tuple[Any, list[Any]]:
    plt = _pyplot()
    cols = min(n, 2)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(6.5 * cols, 4.2 * rows), squeeze=False)
    flat = [ax for row in axes for ax in row]
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def interactions_figure(results: dict[str, Any]) -> Figure:
    """The paper's Figure 3: score against post-demonstration interactions, per domain."""
    from bco.analysis.report import bco0_demo_count

    fig, axes = _grid(len(results))
    for ax, r in zip(axes, results.values(), strict=True):
        bco0 = r.methods.get("bco0")
        if bco0 is not None:
            ax.axhline(
                bco0.normalized_score,
                color="black",
                lw=2,
                label=f"BCO(0): {bco0.pre_demo_interactions:,} pre-demo",
            )
        if "bc" in r.methods:
            ax.axhline(
                r.methods["bc"].normalized_score,
                color="tab:grey",
                ls="--",
                label="BC (true actions, no interaction)",
            )
        for name, method in methods.ADVERSARIAL.items():
            m = r.methods.get(name)
            points = [p for p in (m.curve if m else []) if p["post_demo_interactions"] > 0]
            if points:
                ax.plot(
                    [p["post_demo_interactions"] for p in points],
                    [p["normalized_score"] for p in points],
                    "-",
                    color=method.colour,
                    label=method.label,
                )
        demos = bco0_demo_count(r)
        markers = iter("o^sDv")
        for run in sorted(r.bco_alpha, key=lambda x: x["alpha"]):
            if int(run["demo_episodes"]) == demos and run["post_demo_interactions"] > 0:
                ax.plot(
                    run["post_demo_interactions"],
                    run["normalized_score"],
                    next(markers),
                    ms=8,
                    label=f"BCO(alpha={run['alpha']:g})",
                )
        ax.axhline(1.0, color="tab:blue", ls=":", lw=1)
        ax.axhline(0.0, color="tab:orange", ls=":", lw=1)
        ax.set_xscale("log")
        ax.set_xlabel("post-demonstration interactions")
        ax.set_ylabel("normalized score (random 0, expert 1)")
        ax.set_title(f"{r.env_id}, {demos if demos else '?'} demos")
        ax.legend(fontsize=7, loc="best")
    return fig


def demos_figure(rows: list[dict[str, Any]], env_ids: dict[str, str]) -> Figure:
    """The paper's Figure 4: score against the number of demonstrations, every method."""
    domains = list(env_ids)
    fig, axes = _grid(len(domains))
    for ax, domain in zip(axes, domains, strict=True):
        for offset, (name, method) in enumerate(EVALUATED.items()):
            pts = sorted(
                (r for r in rows if r["domain"] == domain and r["method"] == name),
                key=lambda r: r["demos"],
            )
            if not pts:
                continue
            seeds = sorted({p["seeds"] for p in pts})
            many = f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])
            label = f"{method.label} ({many} seed{'s' if seeds[-1] > 1 else ''})"
            # methods side by side at each demo count, so equal scores do not hide each other
            shift = 1 + 0.015 * (offset - len(EVALUATED) // 2)
            ax.errorbar(
                [p["demos"] * shift for p in pts],
                [p["normalized_score"] for p in pts],
                yerr=[p["stderr"] for p in pts],
                marker="o",
                capsize=3,
                color=method.colour,
                label=label,
            )
        ax.axhline(1.0, color="tab:blue", ls=":", lw=1)
        ax.axhline(0.0, color="tab:orange", ls=":", lw=1)
        counts = sorted({r["demos"] for r in rows if r["domain"] == domain})
        if counts:
            ax.set_xticks(counts)
            ax.set_xlim(0, counts[-1] + 1)
        ax.set_xlabel("demonstrated trajectories")
        ax.set_ylabel("normalized score")
        ax.set_title(env_ids[domain])
        ax.legend(fontsize=7, loc="best")
    return fig


def alpha_figure(results: dict[str, Any]) -> Figure | None:
    """The paper's Figure 5: BCO(alpha) across alpha and demo counts, beside BCO(0)."""
    with_runs = {k: r for k, r in results.items() if r.bco_alpha}
    if not with_runs:
        return None
    fig, axes = _grid(len(with_runs))
    for ax, r in zip(axes, with_runs.values(), strict=True):
        demos = sorted({int(x["demo_episodes"]) for x in r.bco_alpha})
        bco0 = {int(x["demo_episodes"]): x["bco0_normalized_score"] for x in r.bco_alpha}
        ax.plot(demos, [bco0[d] for d in demos], "o-", color="black", label="BCO(0)")
        for alpha in sorted({float(x["alpha"]) for x in r.bco_alpha}):
            runs = {int(x["demo_episodes"]): x for x in r.bco_alpha if x["alpha"] == alpha}
            xs = [d for d in demos if d in runs]
            ax.plot(
                xs, [runs[d]["normalized_score"] for d in xs], "s--", label=f"BCO(alpha={alpha:g})"
            )
        ax.axhline(1.0, color="tab:blue", ls=":", lw=1)
        ax.set_xticks(demos)
        ax.set_xlim(0, demos[-1] + 1)
        low = min(0.0, *(x["normalized_score"] for x in r.bco_alpha), *bco0.values())
        ax.set_ylim(low - 0.05, 1.15)  # the whole random-to-expert range: small gaps look small
        ax.set_xlabel("demonstrated trajectories")
        ax.set_ylabel("normalized score")
        ax.set_title(f"{r.env_id}: BCO(alpha), one seed per cell")
        ax.legend(fontsize=7, loc="best")
    return fig


def report_files(text: str, results: dict[str, Any]) -> dict[str, Any]:
    """What `bco report --out-dir` writes, by path in that folder: results.md, the DVC plot
    tables and the figures that have data."""
    from bco.analysis.report import plot_rows

    rows = plot_rows(results)
    files: dict[str, Any] = {"results.md": text + "\n"}
    files.update({f"plots/{name}.json": table for name, table in rows.items()})
    if not results:
        return files
    env_ids = {k: r.env_id for k, r in results.items()}
    drawn = {
        "interactions": interactions_figure(results),
        "demos": demos_figure(rows["by_demos"], env_ids),
        "bco_alpha": alpha_figure(results),
    }
    files.update({f"figures/{name}.png": fig for name, fig in drawn.items() if fig is not None})
    return files
