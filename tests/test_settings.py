"""Each setting is declared once: the stand-alone commands default to params.yaml's `defaults:`,
every option comes from a settings field, and no choice list is written twice."""

from __future__ import annotations

import re
import subprocess
import sys
from typing import Any, get_args

import pytest
import typer
import yaml

from bco import flags as F
from bco import settings as S
from bco.cli import app
from bco.cli.experts import OVERRIDES
from bco.params_files import DomainSettings

from .conftest import REPO

PARAMS = yaml.safe_load((REPO / "params.yaml").read_text())
SECTIONS = {
    "demos": S.DemosSettings,
    "explore": S.ExploreSettings,
    "inverse_model": S.InverseModelSettings,
    "policy": S.PolicySettings,
    "evaluate": S.EvaluateSettings,
    "bco_alpha": S.BcoAlphaSettings,
    "expert": S.ExpertSettings,
}


def _command(path: str) -> Any:
    command = typer.main.get_command(app)
    for name in path.split():
        command = command.commands[name]
    return command


def _normal(model: type[S.Section], name: str, value: Any) -> Any:
    """A value as the model holds it (params.yaml writes 1e-3 and 0.001 alike)."""
    return getattr(model.model_validate({**_required(model), name: value}), name)


def _required(model: type[S.Section]) -> dict[str, Any]:
    return {"hyperparams": {"n_timesteps": 1}} if model is S.ExpertSettings else {}


@pytest.mark.parametrize("section", sorted(PARAMS["defaults"]))
def test_params_defaults_are_the_models_defaults(section):
    """params.yaml's `defaults:` equal the settings models' defaults value by value, so a
    stand-alone `bco <stage>` with no flags runs what `dvc repro` runs."""
    model = SECTIONS[section]
    defaults = model.model_validate(_required(model))
    for name, value in PARAMS["defaults"][section].items():
        assert getattr(defaults, name) == _normal(model, name, value), f"{section}.{name}"


def _settings_options() -> list[tuple[str, F.Flags, str]]:
    groups = {**F.COMMAND_FLAGS, "expert train": OVERRIDES}
    return [(c, g, n) for c, gs in groups.items() for g in gs for n in g.names()]


@pytest.mark.parametrize(("command", "group", "name"), _settings_options(), ids=str)
def test_every_settings_option_defaults_to_its_field(command, group, name):
    """A command's option is the field: its flag, default and help (expert train's options
    override the params file's, so they default to it)."""
    [param] = [p for p in _command(command).params if group.flag(name) in p.opts]
    field = group.model.model_fields[name]
    expected = None if group is OVERRIDES[0] else field.get_default(call_default_factory=True)
    assert param.default == expected
    assert " ".join((field.description or "").split()) in param.help


def test_the_stand_alone_defaults_are_params_yaml_defaults():
    """Every option a pipeline stage passes has, when left out, params.yaml's default."""
    checked = 0
    for command, group, name in _settings_options():
        written = PARAMS["defaults"].get(group.section, {})
        if group is OVERRIDES[0] or name not in written:
            continue
        [param] = [p for p in _command(command).params if group.flag(name) in p.opts]
        assert param.default == _normal(group.model, name, written[name]), (command, name)
        checked += 1
    assert checked > 40


def test_no_choice_list_is_written_twice():
    """Each Literal's choices appear as a list in bco.settings only."""
    sources = {p: p.read_text() for p in (REPO / "pipeline" / "bco").rglob("*.py")}
    registries = {S.Activation: [], S.SweptMethod: []}  # rows of bco.activations, bco.methods
    for kind in (S.Activation, S.StdHead, S.Weighting, S.Judge, S.RewardSign, S.SweptMethod):
        values = get_args(kind)
        pattern = r"\s*,\s*".join(rf"['\"]{re.escape(v)}['\"]" for v in values[:2])
        found = [p.name for p, text in sources.items() if re.search(pattern, text)]
        assert found == registries.get(kind, ["settings.py"]), (values, found)


def test_every_list_of_methods_is_the_registrys():
    """bco.methods is the one list of methods: the settings' choices, the sweep grid's tables,
    the CLI's --methods, the adversarial baselines and the study's DVC stages all read it."""
    from bco import methods
    from bco.baselines import adversarial
    from bco.cli.sweep import SWEPT_METHODS
    from bco.sweeps import grid

    every = tuple(methods.SWEPT)
    assert S.choices(S.SweptMethod) == SWEPT_METHODS == every
    assert tuple(grid.SEED_KEYS) == tuple(grid.SECTIONS) == every
    assert every[:3] == (grid.BCO0, grid.BC, grid.BCO_ALPHA)
    assert list(methods.EVALUATED) == [m for m in ("bco0", "bc", "gail", "fem", "gaifo")]
    assert set(methods.EVALUATED) == set(every) - {grid.BCO_ALPHA}
    assert set(adversarial.METHODS) == set(grid.ADVERSARIAL) == set(methods.STUDIED)
    assert set(methods.STUDIED) == {n for n in every if methods.SWEPT[n].adversarial}
    stages = yaml.safe_load((REPO / "paper" / "dvc.yaml").read_text())["stages"]
    assert [s for s in stages if s in every] == list(methods.STUDIED)
    fields = set(S.AdversarialSettings.model_fields)
    for method in methods.SWEPT.values():
        assert set(method.unused_settings) <= fields, method.name
        # a cell's settings: the domain's sections, the study's `adversarial` and the TRPO
        # generator's hyperparameters (the expert's rl-zoo3 block)
        known = {*DomainSettings.model_fields, "adversarial", "generator"}
        assert set(method.sections) <= known, method.name
        seeded = {key.split(".")[0] for key in method.seed_params}
        assert seeded <= set(method.sections), method.name


def test_every_activation_has_one_row_in_every_form():
    """bco.activations' numpy function and torch module agree on a grid of inputs, and each
    row names a real ONNX operator."""
    import numpy as np
    import torch
    from onnx import defs

    from bco import activations

    assert S.choices(S.Activation) == tuple(activations.ACTIVATIONS)
    x = np.linspace(-3, 3, 601, dtype=np.float32)
    for name, kind in activations.ACTIVATIONS.items():
        module = activations.torch_module(name)()
        expected = module(torch.from_numpy(x)).numpy()
        np.testing.assert_allclose(kind.numpy(x), expected, rtol=1e-6, atol=1e-7, err_msg=name)
        assert activations.named(type(module)) == name
        assert defs.has(kind.onnx_op), name


def test_the_trpo_arguments_table_is_sb3_contribs_signature():
    """The params check reads TRPO's arguments from a table, not from sb3-contrib (whose import
    loads torch): the table must be the locked release's constructor, and the check must
    stay free of torch."""
    import inspect

    from sb3_contrib import TRPO

    from bco import zoo

    signature = set(inspect.signature(TRPO.__init__).parameters) - {"self", "env"}
    assert set(zoo.TRPO_ARGUMENTS) == signature
    code = (
        "import sys\nfrom bco.io import config\n"
        f"config.check_params({str(REPO / 'params.yaml')!r})\n"
        "assert 'torch' not in sys.modules and 'sb3_contrib' not in sys.modules, 'loaded'"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
