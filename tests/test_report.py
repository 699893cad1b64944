"""`bco report`: every method's scores and interactions, the interaction-ratio claim, seed
sweeps, figures and DVC plot data, from metrics files laid out as the pipeline writes them."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from bco.analysis.report import aggregate_sweep, interactions_to_reach
from bco.analysis.sweeps import bootstrap_interval
from bco.io.results import read_sweep

from .conftest import REPO


def _write(path: Path, data: object) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))


def _evaluation(score: float, expert: float = -100.0, rand: float = -200.0) -> dict:
    mean = rand + score * (expert - rand)
    return {"env_id": "MountainCar-v0", "episodes": 100, "mean_return": mean,
            "stderr_return": 2.0, "expert_return": expert, "random_return": rand,
            "normalized_score": score}  # fmt: skip


@pytest.fixture
def metrics_tree(tmp_path) -> Path:
    m = tmp_path / "data" / "mountaincar" / "metrics"
    _write(m / "evaluate.json", _evaluation(0.8))
    _write(m / "inverse_model.json", {"transitions": 2000})
    _write(m / "bc_evaluate.json", _evaluation(1.0))
    _write(m / "bc.json", {"demo_episodes": 10, "pre_demo_interactions": 0,
                           "post_demo_interactions": 0})  # fmt: skip
    curve = [{"post_demo_interactions": n, "normalized_score": s, "evaluation_interactions": 0}
             for n, s in ((0, 0.0), (40_000, 0.5), (100_000, 0.85), (120_000, 0.7))]  # fmt: skip
    for name, pts in (("gail", curve), ("fem", curve[:2])):
        _write(m / f"{name}_evaluate.json", _evaluation(0.7))
        _write(m / f"{name}.json", {"demo_episodes": 10, "pre_demo_interactions": 0,
                                    "post_demo_interactions": pts[-1]["post_demo_interactions"],
                                    "evaluation_interactions": 5000})  # fmt: skip
        _write(m / f"{name}.curve.json", {"curve": pts})
    runs = [{"method": "bco0", "seed": s, "demos": d, "normalized_score": x}
            for d, xs in ((1, (0.2, 0.4, 0.6)), (10, (0.8, 0.8, 0.9)))
            for s, x in enumerate(xs)]  # fmt: skip
    _write(tmp_path / "data" / "sweeps" / "mountaincar.json", {"runs": runs})
    (tmp_path / "params.yaml").write_text("domains:\n  mountaincar:\n    demos: {used: 10}\n")
    return tmp_path


def test_sweep_aggregates_mean_and_standard_error(metrics_tree):
    rows = aggregate_sweep(read_sweep(metrics_tree / "data" / "sweeps" / "mountaincar.json"))
    one = next(r for r in rows if r["demos"] == 1)
    assert one["seeds"] == 3 and one["mean"] == pytest.approx(0.4)
    assert one["stderr"] == pytest.approx(0.2 / 3**0.5)  # sample std 0.2 over 3 seeds


def test_bootstrap_interval_covers_the_mean_as_the_normal_theory_says():
    """For many seeds the 95% percentile-bootstrap interval of the mean is the normal one,
    mean +- 1.96 s.e. (to a few percent); one seed, or identical ones, give a point."""
    x = np.random.default_rng(0).normal(0.5, 0.1, size=400)
    low, high = bootstrap_interval(list(x))
    half = 1.96 * x.std(ddof=1) / len(x) ** 0.5
    assert low == pytest.approx(x.mean() - half, abs=0.1 * half)
    assert high == pytest.approx(x.mean() + half, abs=0.1 * half)
    assert bootstrap_interval([0.7]) == (0.7, 0.7)
    assert bootstrap_interval([1.0, 1.0, 1.0]) == (1.0, 1.0)


def test_the_uncertainty_rank_correlation_is_summarised_across_seeds():
    runs = [{"method": "bco0", "seed": s, "demos": 10, "normalized_score": 0.9,
             "inference_uncertainty_error_spearman": v}
            for s, v in enumerate((0.1, 0.2, 0.5, 0.6, 0.7))]  # fmt: skip
    (row,) = aggregate_sweep(runs)
    rank = row["uncertainty_error_spearman"]
    assert rank["median"] == 0.5 and rank["seeds"] == 5 and rank["below_0.3"] == 2
    assert rank["ci_low"] <= 0.5 <= rank["ci_high"]


def test_interactions_to_reach_takes_the_first_crossing():
    curve = [{"post_demo_interactions": n, "normalized_score": s} for n, s in ((0, 0.1), (5, 0.9))]
    assert interactions_to_reach(curve, 0.8) == 5
    assert interactions_to_reach(curve, 0.95) is None


def test_report_writes_tables_figures_and_plot_data(cli, metrics_tree):
    data, out = metrics_tree / "data", metrics_tree / "reports"
    params = metrics_tree / "params.yaml"
    r = cli("report", "--data", str(data), "--params", str(params), "--out-dir", str(out))
    assert r.code == 0, r.err
    text = (out / "results.md").read_text()
    bco0 = next(line for line in text.splitlines() if "| BCO(0) |" in line)
    # the sweep's aggregate at the pipeline's demo count, this run (seed 0) beside it
    assert "| **0.833** [0.800, 0.900] | 3 | 0.800 ± 0.020 |" in bco0, bco0
    assert "| 2,000 | 0 |" in bco0 and "| 10 |" in bco0
    gail = next(line for line in text.splitlines() if "| GAIL |" in line)
    assert "| no sweep | - | 0.700 ± 0.020 |" in gail, gail
    lines = text.splitlines()
    gail_result = next(line for line in lines if line.count("|") == 13 and "| GAIL |" in line)
    assert "| 0 | 120,000 | 5,000 |" in gail_result  # pre, post, evaluation interactions
    gail_reach = next(line for line in lines if line.count("|") == 9 and "| GAIL |" in line)
    assert (
        "| 100,000 | 50.0x | 0.850 | 0.000 |" in gail_reach
    )  # first point >= 0.8; 100,000 / 2,000
    fem = next(line for line in lines if line.count("|") == 9 and "| FEM |" in line)
    assert "not within 40,000" in fem and "> 20.0x" in fem
    assert "| 1 | 3 | 0.400 [0.200, 0.600] | 0.115 | - |" in text  # the sweep row
    for name in ("interactions", "demos"):
        png = (out / "figures" / f"{name}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    by_demos = json.loads((out / "plots" / "by_demos.json").read_text())
    assert {(row["method"], row["demos"]) for row in by_demos} >= {("bco0", 1), ("gail", 10)}
    swept = next(row for row in by_demos if row["method"] == "bco0" and row["demos"] == 10)
    assert swept["seeds"] == 3  # the sweep replaces the single pipeline run in the figure
    by_x = json.loads((out / "plots" / "by_interactions.json").read_text())
    assert len([row for row in by_x if row["method"] == "gail"]) == 4


def test_compare_says_whether_a_run_lies_within_its_seeds(cli, metrics_tree, tmp_path):
    """BCO(0)'s run (0.8) lies within the sweep's seeds at 10 demos (0.8, 0.8, 0.9); moved to
    0.5 it lies below them all, and --strict turns that into exit status 1. GAIL has no sweep
    and is left out."""
    data, params = metrics_tree / "data", metrics_tree / "params.yaml"
    out = tmp_path / "compare.json"
    r = cli("compare", "--data", str(data), "--params", str(params), "--out", str(out))
    assert r.code == 0, r.err
    (row,) = json.loads(out.read_text())
    assert row["method"] == "BCO(0)" and row["verdict"] == "within" and row["seeds"] == 3
    assert (row["seed_min"], row["seed_max"]) == (0.8, 0.9)
    assert "1 of 1 scores lie within their seeds' range" in r.err
    _write(data / "mountaincar" / "metrics" / "evaluate.json", _evaluation(0.5))
    r = cli("compare", "--data", str(data), "--params", str(params), "--strict", "--out", str(out))
    assert r.code == 1 and "0 of 1 scores lie within" in r.err
    assert json.loads(out.read_text())[0]["verdict"] == "below all seeds"
    r = cli("compare", "--data", str(data), "--sweeps", str(tmp_path / "none"))
    assert r.code == 2 and "no sweeps folder" in r.err


def test_a_domain_without_an_expert_is_reported_against_its_demonstrator():
    """An imported domain's scores are the share of its demonstrator's return: the report marks
    it and says so; a domain with raw returns only (no reference at all) is left out."""
    from bco.analysis.report import collect, results_markdown
    from bco.types import DomainMetrics

    shared = {"env_id": "CartPole-v1", "episodes": 10, "stderr_return": 1.0}
    imported = {**shared, "mean_return": 300.0, "expert_return": None, "random_return": 20.0,
                "reference": "demonstrator", "demonstrator_return": 500.0,
                "normalized_score": 280 / 480, "share_of_demonstrator": 280 / 480}  # fmt: skip
    raw = {**shared, "mean_return": 30.0, "expert_return": None, "random_return": 20.0,
           "normalized_score": None}  # fmt: skip
    tree = {
        "pole": DomainMetrics("pole", {"evaluate.json": imported}, [], []),
        "raw": DomainMetrics("raw", {"evaluate.json": raw}, [], []),
    }
    results = collect(tree, {"pole": 3})
    assert list(results) == ["pole"] and results["pole"].reference == "demonstrator"
    text = results_markdown(results)
    assert "| CartPole-v1 | 500.00 (demonstrator) | 20.00 |" in text
    assert "| 0.583 ± 0.002 |" in text and "share of the demonstrator's return" in text


def test_compare_fits_80_columns_and_keeps_every_number_whole(cli, monkeypatch, tmp_path):
    """The committed runs against their sweeps in an 80-column terminal: the text wraps, no
    number, name or column is cut."""
    monkeypatch.setenv("COLUMNS", "80")
    out = tmp_path / "compare.json"
    r = cli("compare", "--out", str(out))
    assert r.code == 0, r.err
    lines = [x for x in r.out.splitlines() if not x.endswith(str(out))]  # the tables, not the path
    assert max(len(line) for line in lines) <= 80, [x for x in lines if len(x) > 80]
    assert "…" not in r.out
    assert sum("verdict" in line for line in lines) == 2  # the tool's table and the study's
    rows = json.loads(out.read_text())
    assert len(rows) > 10
    for row in rows:
        [line] = [x for x in lines if x.split()[:2] == [row["domain"], row["method"]]]
        assert f" {row['run']:.3f} " in line
        assert f"{row['seed_min']:.3f}-{row['seed_max']:.3f}" in line


def test_strict_compare_judges_the_tools_runs_and_shows_the_studys_apart(cli, tmp_path):
    """The committed metrics, with each tool run (dvc repro) moved to its seeds' mean: --strict
    passes, though the study's GAIL CartPole run (dvc repro -P, which a plain repro does not
    rerun) lies below its seeds: it is shown in its own table and not judged. Whether the
    committed seed-0 runs themselves lie within depends on the CPU that made them."""
    data = tmp_path / "data"
    shutil.copytree(REPO / "data" / "sweeps", data / "sweeps")
    for metrics in (REPO / "data").glob("*/metrics"):
        shutil.copytree(metrics, data / metrics.parent.name / "metrics")
    out = tmp_path / "compare.json"
    assert cli("compare", "--data", str(data), "--out", str(out)).code == 0
    runs = {"BCO(0)": "evaluate.json", "BC": "bc_evaluate.json", "BCO(alpha": "bco_alpha.json"}
    tool = [x for x in json.loads(out.read_text()) if x["pipeline"] == "tool"]
    for row in tool:
        name = next(f for m, f in runs.items() if row["method"].split("=")[0] == m)
        path = data / row["domain"] / "metrics" / name
        path.write_text(json.dumps({**json.loads(path.read_text()),
                                    "normalized_score": row["seed_mean"]}))  # fmt: skip
    r = cli("compare", "--data", str(data), "--strict", "--out", str(out))
    assert r.code == 0, r.err
    tool_table, study = r.out.split("the study's runs (dvc repro -P)")
    assert "the tool's runs (dvc repro)" in tool_table and "GAIL" not in tool_table
    assert "GAIL" in study
    rows = json.loads(out.read_text())
    assert len([x for x in rows if x["pipeline"] == "tool"]) == len(tool) >= 14
    gail = next(x for x in rows if x["domain"] == "cartpole" and x["method"] == "GAIL")
    assert gail["pipeline"] == "study" and gail["verdict"] == "below all seeds"
    assert {x["pipeline"] for x in rows if x["method"].startswith(("BCO", "BC"))} == {"tool"}
    assert "tool: " in r.err and "study: " in r.err
