"""`bco sweep` without Ray: the grid and its keys, a cell against the pipeline's own run, the
stored files, the aggregate over seeds, and one-line refusals. Ray's part: test_sweep_ray.py."""

from __future__ import annotations

import dataclasses
import json
import math
import shlex
import sys
from pathlib import Path

import pytest
import yaml

from bco import io
from bco.analysis.sweeps import aggregate_sweep, merge_runs
from bco.io import config
from bco.io import sweeps as sweep_io
from bco.stages.explore import planned_steps
from bco.sweeps import cells, grid

from .conftest import REPO
from .sweep_project import CELLS, make_project, plans_and_inputs, serial_rows
from .test_dvc import BCO0_AND_BC_STAGES


@pytest.fixture(scope="module")
def project(tmp_path_factory) -> Path:
    return make_project(tmp_path_factory.mktemp("sweep"))


def test_grid_expands_every_method_demo_count_alpha_and_seed(project):
    plans, _ = plans_and_inputs(project)
    cells_ = [p.cell for p in plans]
    assert len(cells_) == CELLS
    assert {(c.method, c.demos, c.alpha) for c in cells_} == {
        ("bco0", 1, None), ("bco0", 2, None), ("bc", 2, None), ("bco_alpha", 1, 0.01),
    }  # fmt: skip
    assert {c.seed for c in cells_} == {0, 1}
    assert len({p.key for p in plans}) == CELLS
    for p in plans:  # the seed is set where each method's stages read it, nothing else changes
        s, seed = p.settings, p.cell.seed
        if p.cell.method == "bco0":
            assert (s["explore"]["seed"], s["inverse_model"]["seed"], s["policy"]["seed"]) == (
                seed, seed, seed,
            )  # fmt: skip
        if p.cell.method == "bc":
            assert s["policy"]["seed"] == seed and "explore" not in s
        if p.cell.method == "bco_alpha":
            assert s["bco_alpha"]["seed"] == seed and s["alpha"] == 0.01
        assert s["evaluate"] == {"episodes": 3, "seed": 5}
    by = {(p.cell.method, p.cell.demos, p.cell.seed): p for p in plans}
    # BCO(0) and BCO(alpha) at one demo count share one seed's exploration and inverse model;
    # at another count the (auto) exploration is chosen by other demos
    assert by["bco0", 1, 0].pre_demo_key != by["bco0", 2, 0].pre_demo_key
    assert by["bco0", 1, 0].pre_demo_key == by["bco_alpha", 1, 0].pre_demo_key
    assert by["bco0", 1, 0].pre_demo_key != by["bco0", 1, 1].pre_demo_key
    assert by["bc", 2, 0].pre_demo_key is None


def _changed(params, section, **values):
    """The params with values of cartpole's `section` changed (the models are frozen)."""
    domain = params.domains["cartpole"]
    block = getattr(domain, section).model_copy(update=values)
    domains = {**params.domains, "cartpole": domain.model_copy(update={section: block})}
    return params.model_copy(update={"domains": domains})


def test_keys_change_with_settings_inputs_and_code_only(project):
    params = config.check_params(project / "params.yaml")
    study = config.check_study(project / "paper" / "params.yaml", params)

    def keys(p=params, inputs="i", code="c"):
        return [x.key for x in grid.expand(p, study, inputs={"cartpole": inputs}, code=code)]

    base = keys()
    assert keys() == base  # stable: a rerun finds its cells
    assert keys(code="d") != base and keys(inputs="j") != base
    changed = _changed(params, "evaluate", episodes=4)
    assert all(a != b for a, b in zip(keys(changed), base, strict=True))
    changed = _changed(params, "explore", steps=500)  # BC does not explore: its keys stay
    plans = grid.expand(changed, study, inputs={"cartpole": "i"}, code="c")
    for plan, old in zip(plans, base, strict=True):
        assert (plan.key == old) == (plan.cell.method == "bc")


def test_keys_cover_the_uncertainty_options_only_where_they_change_the_run(project):
    """A cell's settings hold every value its run reads, and only those: BC, which clones the
    true actions, ignores the weighting, and a cloning that drops nothing its drop fraction."""
    params = config.check_params(project / "params.yaml")
    study = config.check_study(project / "paper" / "params.yaml", params)

    def plans(p):
        return {x.cell: x for x in grid.expand(p, study, inputs={"cartpole": "i"}, code="c")}

    base = plans(params)
    for cell, plan in base.items():
        assert ("weighting" in plan.settings["policy"]) == (cell.method != "bc")
        assert "drop_fraction" not in plan.settings["policy"]
    changed = _changed(params, "policy", drop_fraction=0.3)  # weighting none: nothing dropped
    assert {c: x.key for c, x in plans(changed).items()} == {c: x.key for c, x in base.items()}
    changed = _changed(params, "policy", drop_fraction=0.3, weighting="drop")
    for cell, plan in plans(changed).items():  # BCO(alpha) clones inferred labels too
        assert (plan.key == base[cell].key) == (cell.method == "bc"), cell
        if cell.method != "bc":
            assert plan.settings["policy"]["drop_fraction"] == 0.3
    changed = _changed(params, "inverse_model", std_head="input")
    for cell, plan in plans(changed).items():
        assert (plan.key == base[cell].key) == (cell.method == "bc"), cell


def test_an_auto_exploration_reads_its_cells_demos_and_a_fixed_one_keeps_its_keys(project):
    """A fixed exploration's cells keep the keys they had before `strategy` existed (its probe
    share changes nothing); an auto exploration chooses by the cell's demos, so cells at other
    demo counts no longer share one pre-demonstration run, and BCO(alpha) still shares BCO(0)'s."""
    params = config.check_params(project / "params.yaml")
    study = config.check_study(project / "paper" / "params.yaml", params)

    def plans(p):
        return {x.cell: x for x in grid.expand(p, study, inputs={"cartpole": "i"}, code="c")}

    fixed = _changed(params, "explore", strategy="fixed")
    base = plans(fixed)
    assert all("strategy" not in x.settings.get("explore", {}) for x in base.values())
    same = plans(_changed(fixed, "explore", probe_share=0.3, probe_episodes=2))
    assert {c: x.key for c, x in same.items()} == {c: x.key for c, x in base.items()}
    by = {(c.method, c.demos, c.seed): x for c, x in base.items()}
    assert by["bco0", 1, 0].pre_demo_key == by["bco0", 2, 0].pre_demo_key  # one exploration
    auto = plans(_changed(params, "explore", strategy="auto"))
    for cell, plan in auto.items():
        assert (plan.key == base[cell].key) == (cell.method == "bc"), cell
    by = {(c.method, c.demos, c.seed): x for c, x in auto.items()}
    assert by["bco0", 1, 0].pre_demo_key != by["bco0", 2, 0].pre_demo_key
    assert by["bco0", 1, 0].pre_demo_key == by["bco_alpha", 1, 0].pre_demo_key


@pytest.mark.parametrize(("option", "value"), [("form", "forward"), ("prior", "demos")])
def test_the_papers_inverse_model_keeps_its_keys_and_another_one_reruns(project, option, value):
    """The direct form and the uniform prior, the only ones before `form` and `prior` existed,
    are left out of a cell's settings (its cells keep their keys); another form or prior reruns
    the cells that fit an inverse model."""
    params = config.check_params(project / "params.yaml")
    study = config.check_study(project / "paper" / "params.yaml", params)

    def plans(p):
        return {x.cell: x for x in grid.expand(p, study, inputs={"cartpole": "i"}, code="c")}

    base = plans(params)
    assert all(option not in x.settings.get("inverse_model", {}) for x in base.values())
    other = plans(_changed(params, "inverse_model", **{option: value}))
    for cell, plan in other.items():
        assert (plan.key == base[cell].key) == (cell.method == "bc"), cell
        if cell.method != "bc":
            assert plan.settings["inverse_model"][option] == value


def test_a_fixed_cell_explores_as_the_paper_did_and_an_auto_one_by_its_demos(project):
    """A fixed strategy, left out of the cell's settings, still means fixed, though auto is the
    default: the cell's exploration is the paper's, `steps` interactions; an auto cell's holds
    its probes too, chosen by the cell's own demos."""
    params = config.check_params(project / "params.yaml")
    study = config.check_study(project / "paper" / "params.yaml", params)
    _, inputs = plans_and_inputs(project)
    for strategy, steps in (("fixed", 400), ("auto", 600)):
        changed = _changed(params, "explore", strategy=strategy)
        plans = grid.expand(changed, study, inputs={"cartpole": "i"}, code="c")
        [plan] = [p for p in plans if (p.cell.method, p.cell.demos, p.cell.seed) == ("bco0", 1, 0)]
        explored = cells.pre_demo(plan.settings, inputs["cartpole"]).transitions
        assert len(explored) == steps and (explored.meta.get("strategy") == "auto") == (
            strategy == "auto"
        )


def test_code_version_covers_computing_code_not_presentation(tmp_path, monkeypatch):
    import bco

    package = Path(bco.__file__).parent
    fake = tmp_path / "bco"
    for rel in ("__init__.py", "training.py", "cli/app.py", "sweeps/driver.py"):
        (fake / rel).parent.mkdir(parents=True, exist_ok=True)
        (fake / rel).write_text((package / rel).read_text())
    monkeypatch.setattr(bco, "__file__", str(fake / "__init__.py"))
    before = sweep_io.code_version()
    (fake / "cli/app.py").write_text("# a new help text\n")
    (fake / "sweeps/driver.py").write_text("# another scheduler\n")
    assert sweep_io.code_version() == before
    (fake / "training.py").write_text("# another optimiser\n")
    assert sweep_io.code_version() != before


def test_code_version_ignores_comments_docstrings_and_layout(tmp_path, monkeypatch):
    """Cells stay valid across edits that cannot change a number; any change of code counts."""
    import bco

    fake = tmp_path / "bco"
    fake.mkdir()
    (fake / "__init__.py").write_text("")
    module = fake / "training.py"
    module.write_text('"""Fits."""\n\n\ndef rate(x):\n    """The rate."""\n    return x * 2\n')
    monkeypatch.setattr(bco, "__file__", str(fake / "__init__.py"))
    before = sweep_io.code_version()
    module.write_text("def rate(x):  # why: doubled\n    return (\n        x * 2\n    )\n")
    assert sweep_io.code_version() == before
    module.write_text('def rate(x):\n    """Now documented otherwise."""\n    return x * 3\n')
    assert sweep_io.code_version() != before
    module.write_text('def rate(x):\n    return x * 2\n\n\nRATE = "a string value"\n')
    assert sweep_io.code_version() != before


def test_adversarial_modules_key_the_adversarial_cells_only(tmp_path, monkeypatch):
    """Editing GAIL/GAIfO/FEM's own modules changes their cells' code version, not the others';
    and none of the BCO and BC cells' modules imports them (else that split would be unsound)."""
    import subprocess
    import sys

    import bco

    package = Path(bco.__file__).parent
    fake = tmp_path / "bco"
    for rel in ("__init__.py", "training.py", *sweep_io.ADVERSARIAL_ONLY):
        (fake / rel).parent.mkdir(parents=True, exist_ok=True)
        (fake / rel).write_text((package / rel).read_text())
    monkeypatch.setattr(bco, "__file__", str(fake / "__init__.py"))
    before = sweep_io.code_version(), sweep_io.code_version(adversarial=True)
    assert before[0] != before[1]
    (fake / sweep_io.ADVERSARIAL_ONLY[0]).write_text("# a faster generator\n")
    after = sweep_io.code_version(), sweep_io.code_version(adversarial=True)
    assert after[0] == before[0] and after[1] != before[1]
    # What cells.py imports for BCO(0), BC and BCO(alpha) cells (its imports are lazy)
    used = ["bco.sweeps.cells", "bco.stages.explore", "bco.stages.inverse_model",
            "bco.stages.clone", "bco.stages.infer", "bco.stages.bco_alpha", "bco.baselines.bc",
            "bco.training", "bco.analysis.audit"]  # fmt: skip
    forbidden = [f"bco.{m[:-3].replace('/', '.')}" for m in sweep_io.ADVERSARIAL_ONLY]
    code = f"import sys, {', '.join(used)}; print([m for m in {forbidden!r} if m in sys.modules])"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"


def test_a_domain_can_run_fewer_seeds_and_alphas(project):
    """domain_seeds and domain_alphas (Ant's minutes-long cells) narrow one domain's grid."""
    params = config.check_params(project / "params.yaml")
    study = config.check_study(project / "paper" / "params.yaml", params)
    full = grid.expand(params, study, inputs={"cartpole": "i"}, code="c")
    study.sweep.domain_seeds["cartpole"] = 1
    study.sweep.domain_alphas["cartpole"] = [0.5]
    narrow = grid.expand(params, study, inputs={"cartpole": "i"}, code="c")
    assert {p.cell.seed for p in full} == {0, 1} and {p.cell.seed for p in narrow} == {0}
    assert len(narrow) == len(full) // 2
    assert {p.cell.alpha for p in narrow if p.cell.method == "bco_alpha"} == {0.5}
    assert (
        grid.expand(params, study, inputs={"cartpole": "i"}, code="c", seeds=2)[-1].cell.seed == 1
    )


def test_adversarial_cells_take_their_own_code_version(project):
    params = config.check_params(project / "params.yaml")
    study = config.check_study(project / "paper" / "params.yaml", params)
    study.sweep.domains["cartpole"]["gail"] = [2]

    def plans(**code):
        return grid.expand(params, study, inputs={"cartpole": "i"}, code="c", **code)

    for plan, other in zip(plans(), plans(adversarial_code="a"), strict=True):
        assert (plan.key == other.key) == (plan.cell.method != "gail"), plan.cell
        assert other.code == ("a" if plan.cell.method == "gail" else "c")


def test_a_cell_reproduces_the_pipelines_own_run(cli, tmp_path, monkeypatch):
    """Seed 0 of MountainCar BCO(0) and BC at 10 demos, run as sweep cells, give exactly the
    numbers of dvc.yaml's own stage commands for that domain, run here on this machine (the
    committed metrics come from another CPU, so they are not the reference)."""
    from dvc.repo import Repo

    commands = {s.name: s.cmd for s in Repo(str(REPO)).index.stages}
    monkeypatch.chdir(REPO)  # the commands name the committed expert by its relative path
    for stage in BCO0_AND_BC_STAGES:
        argv = shlex.split(
            commands[f"{stage}@mountaincar"].replace("data/mountaincar/", f"{tmp_path}/")
        )
        assert argv[0] == "bco"
        r = cli(*argv[1:])
        assert r.code == 0, (stage, r.err)
    params = config.check_params(REPO / "params.yaml")
    study = config.check_study(REPO / "paper" / "params.yaml", params)
    demos, actions = (
        io.read_demos(tmp_path / "demos.parquet"),
        io.read_demo_actions(tmp_path / "demo_actions.withheld.parquet"),
    )
    reference = io.read_reference(REPO / "data/experts/mountaincar/expert.json")
    inputs = cells.DomainInputs(demos, actions, reference)
    plans = grid.expand(
        params, study, inputs={"mountaincar": "-"}, code="-", domains=["mountaincar"],
        methods=["bco0", "bc"], seeds=1,
    )  # fmt: skip
    by = {(p.cell.method, p.cell.demos): p for p in plans}
    rows = serial_rows([by["bco0", 10], by["bc", 10]], {"mountaincar": inputs})
    bco0, bc = (rows[by[m, 10].key] for m in ("bco0", "bc"))
    metrics = tmp_path / "metrics"
    for row, name in ((bco0, "evaluate"), (bc, "bc_evaluate")):
        pipeline = json.loads((metrics / f"{name}.json").read_text())
        assert row["mean_return"] == pipeline["mean_return"]
        assert row["normalized_score"] == pipeline["normalized_score"]
    inference = json.loads((metrics / "inference.json").read_text())
    assert bco0["inference_accuracy"] == inference["accuracy"]
    domain = params.domains["mountaincar"]  # its probes too, with strategy auto
    planned = planned_steps(domain.env_spec().describe(), domain.explore)
    assert bco0["pre_demo_interactions"] == planned > domain.explore.steps


def test_store_keeps_finished_cells_and_sweeps_keep_other_methods_rows(project, tmp_path):
    plans, _ = plans_and_inputs(project)
    store = sweep_io.CellStore(tmp_path, "v1")
    first = plans[0]
    row = {**dataclasses.asdict(first.cell), "normalized_score": 0.5, "cell": first.key}
    store.save("cartpole", first.key, row, first.settings)
    cells_ = [(p.cell.domain, p.key) for p in plans]
    assert store.finished(cells_) == {first.key: row}
    record = json.loads(store.path("cartpole", first.key).read_text())
    assert record["settings"] == first.settings and record["code_version"] == "v1"
    earlier = [
        {"method": "gail", "demos": 2, "seed": 0, "normalized_score": 0.1},
        {"method": row["method"], "demos": 1, "seed": 9, "normalized_score": 0.9},
    ]
    merged = merge_runs(earlier, [row])  # gail kept; the swept method's old row replaced
    assert sorted(r["method"] for r in merged) == sorted(["gail", row["method"]])
    assert row in merged and earlier[1] not in merged


def test_aggregate_gives_mean_standard_error_and_seeds_per_setting():
    runs = [
        {"method": "bco0", "demos": 1, "seed": s, "normalized_score": v}
        for s, v in ((1, 0.5), (0, 0.3), (2, 0.4))
    ] + [
        {"method": "bco_alpha", "alpha": a, "demos": 10, "seed": 0, "normalized_score": a * 10}
        for a in (0.01, 0.002)
    ]  # fmt: skip
    rows = aggregate_sweep(runs)
    assert [(r["method"], r["alpha"]) for r in rows] == [
        ("bco0", None), ("bco_alpha", 0.002), ("bco_alpha", 0.01),
    ]  # fmt: skip
    first = rows[0]
    assert first["seeds"] == 3 and first["seed_values"] == [0, 1, 2]
    assert first["scores"] == [0.3, 0.5, 0.4]
    assert math.isclose(first["mean"], 0.4) and math.isclose(first["stderr"], 0.1 / math.sqrt(3))


def _study_with(project: Path, tmp_path: Path, sweep: dict) -> Path:
    study = yaml.safe_load((project / "paper" / "params.yaml").read_text())
    study["sweep"] = sweep
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(study))
    return path


@pytest.mark.parametrize(
    ("sweep", "message"),
    [
        ({"seeds": 2, "domains": {"cartpole": {"bco0": [3]}}},
         "sweep.domains.cartpole.bco0: demo counts [3] exceed the 2 recorded"),
        ({"seeds": 2, "domains": {"hopper": {"bco0": [1]}}},
         "sweep.domains.hopper: not a domain of params.yaml"),
        ({"seeds": 2, "domains": {"cartpole": {"bco1": [1]}}}, "sweep.domains.cartpole.bco1"),
        ({"seeds": 0, "domains": {"cartpole": {"bc": [1]}}}, "sweep.seeds"),
    ],
)  # fmt: skip
def test_bad_sweep_grids_are_refused_naming_the_key(cli, project, tmp_path, sweep, message):
    study = _study_with(project, tmp_path, sweep)
    r = cli("sweep", "--params", str(project / "params.yaml"), "--study", str(study), "--data",
            str(project / "data"), "--out", str(tmp_path / "out"), "--dry-run")  # fmt: skip
    assert r.code == 2
    assert r.err.startswith("error: ") and message in r.err and len(r.err.splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_sweep_refuses_unknown_methods_and_missing_demos_in_one_line(cli, project, tmp_path):
    common = ("--params", str(project / "params.yaml"), "--study",
              str(project / "paper" / "params.yaml"), "--out", str(tmp_path / "out"))  # fmt: skip
    r = cli("sweep", *common, "--data", str(project / "data"), "--methods", "bco0,gial")
    assert r.code == 2 and "unknown method 'gial'" in r.err and len(r.err.splitlines()) == 1
    r = cli("sweep", *common, "--data", str(tmp_path / "nowhere"))
    assert r.code == 2 and "dvc repro demos@cartpole" in r.err and len(r.err.splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_dry_run_lists_what_is_left_to_run(cli, project, tmp_path):
    plans, _ = plans_and_inputs(project, code=sweep_io.code_version())
    store = sweep_io.CellStore(tmp_path)
    row = {**dataclasses.asdict(plans[0].cell), "normalized_score": 1.0}
    store.save("cartpole", plans[0].key, row, plans[0].settings)
    r = cli("sweep", "--params", str(project / "params.yaml"), "--study",
            str(project / "paper" / "params.yaml"), "--data", str(project / "data"),
            "--out", str(tmp_path), "--dry-run")  # fmt: skip
    assert r.code == 0, r.err
    assert f"{CELLS} cells: 1 finished, {CELLS - 1} to run" in r.err
    listed = r.out.strip().splitlines()
    assert len(listed) == CELLS - 1 and plans[0].cell.label not in listed


def test_prune_deletes_only_cells_the_grid_no_longer_has_and_only_when_complete(
    cli, project, tmp_path
):
    plans, _ = plans_and_inputs(project, code=sweep_io.code_version())
    store = sweep_io.CellStore(tmp_path)
    for plan in plans[1:]:
        row = {**dataclasses.asdict(plan.cell), "normalized_score": 1.0, "cell": plan.key}
        store.save(plan.cell.domain, plan.key, row, plan.settings)
    for key in ("0" * 64, "1" * 64):  # cells of an earlier code version, say
        store.save("cartpole", key, {"normalized_score": 0.0}, {})
    common = ("sweep", "--params", str(project / "params.yaml"), "--study",
              str(project / "paper" / "params.yaml"), "--data", str(project / "data"),
              "--out", str(tmp_path), "--prune")  # fmt: skip
    r = cli(*common, "--dry-run")
    assert r.code == 0 and "2 stored cells are not in the grid" in r.err, r.err
    assert len(list(store.folder.glob("*/*.json"))) == CELLS + 1  # nothing deleted
    r = cli(*common, "--domains", "cartpole")
    assert r.code == 2 and "--prune keeps the whole grid's cells" in r.err
    plan = plans[0]  # the grid complete: nothing left to run, so no Ray needed
    store.save(plan.cell.domain, plan.key,
               {**dataclasses.asdict(plan.cell), "normalized_score": 1.0, "cell": plan.key},
               plan.settings)  # fmt: skip
    r = cli(*common)
    assert r.code == 0 and "deleted 2 stored cells" in r.err, r.err
    assert sorted(p.stem for p in store.folder.glob("*/*.json")) == sorted(p.key for p in plans)


def test_an_address_without_a_cluster_is_refused_in_one_line(cli, project, tmp_path):
    """Ray itself retries for minutes; the sweep says at once, and writes nothing."""
    r = cli("sweep", "--params", str(project / "params.yaml"), "--study",
            str(project / "paper" / "params.yaml"), "--data", str(project / "data"),
            "--out", str(tmp_path / "out"), "--address", "127.0.0.1:1")  # fmt: skip
    assert r.code == 2 and "--address 127.0.0.1:1: no Ray cluster answers there" in r.err
    assert len(r.err.strip().splitlines()) == 1 and not (tmp_path / "out").exists()


def test_without_ray_the_sweep_says_how_to_install_it(cli, project, tmp_path, monkeypatch):
    """Ray is the `sweep` extra: where it is missing, one line names it; a dry run needs none."""
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` fails, as where it is absent
    common = ("sweep", "--params", str(project / "params.yaml"), "--study",
              str(project / "paper" / "params.yaml"), "--data", str(project / "data"),
              "--out", str(tmp_path / "out"))  # fmt: skip
    assert cli(*common, "--dry-run").code == 0
    r = cli(*common)
    assert r.code == 2 and "pip install 'bco[sweep]'" in r.err
    assert len(r.err.strip().splitlines()) == 1 and not (tmp_path / "out").exists()
