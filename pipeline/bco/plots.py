"""Figures (PNG, written atomically). matplotlib is imported only here, and only when drawing."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bco import artifacts


def audit_figure(report: dict[str, Any], path: Path) -> None:
    """Confidence histogram and per-episode confidence (and accuracy or error, if known)."""
    import matplotlib

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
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
    fig.tight_layout()
    with artifacts.atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)
