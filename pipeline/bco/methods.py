"""The method registry: every method the study compares, with what the report, the sweeps and
the figures need to know of it (label, whether it reads true actions, its files and stages)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Method:
    """One method of the comparison."""

    name: str
    """Short name: file names, sweep cells, plot keys, `sweep:` grid keys."""
    label: str
    """How tables and figures name it."""
    uses_true_actions: bool
    """Whether it reads the demonstrator's withheld actions (BCO never does)."""
    evaluation_metrics: str | None
    """Metrics file of its final evaluation, under data/<domain>/metrics/ (None: BCO(alpha),
    with one file per alpha and demo count, layout.bco_alpha_metrics)."""
    training_metrics: str | None
    """Metrics file of its training (interaction counts), if it has one."""
    seed_params: tuple[str, ...]
    """Params under domains.<d> that a seed sweep sets together (the last names the seed)."""
    sections: tuple[str, ...]
    """The params sections its run reads, and so its sweep cells' keys cover."""
    colour: str | None
    """Matplotlib colour in the figures (None: BCO(alpha), one per alpha from the cycle)."""
    adversarial: bool = False
    """Learns a reward and optimises it with TRPO (GAIL, GAIfO, FEM)."""
    what: str = ""
    """One line on what it learns from: the study's stage comments (paper/dvc.yaml)."""
    unused_settings: tuple[str, ...] = ()
    """`adversarial` settings its run does not read: left out of its stage's command."""


_PRE_DEMO = ("explore", "inverse_model")
_ADVERSARIAL_SECTIONS = ("adversarial", "generator", "evaluate")

BCO0 = Method(
    "bco0", "BCO(0)", False, "evaluate.json", "inverse_model.json",
    seed_params=(*(f"{s}.seed" for s in _PRE_DEMO), "policy.seed"),
    sections=(*_PRE_DEMO, "policy", "evaluate"), colour="black",
)  # fmt: skip
BC = Method(
    "bc", "BC", True, "bc_evaluate.json", "bc.json",
    seed_params=("policy.seed",), sections=("policy", "evaluate"), colour="tab:grey",
)  # fmt: skip
BCO_ALPHA = Method(
    "bco_alpha", "BCO(alpha)", False, None, None,
    seed_params=(*(f"{s}.seed" for s in _PRE_DEMO), "bco_alpha.seed"),
    sections=(*_PRE_DEMO, "policy", "evaluate", "bco_alpha"), colour=None,
)  # fmt: skip
GAIL = Method(
    "gail", "GAIL", True, "gail_evaluate.json", "gail.json", seed_params=("adversarial.seed",),
    sections=_ADVERSARIAL_SECTIONS, colour="tab:red", adversarial=True,
    what="Baseline GAIL: a discriminator on (s, a), with the TRUE demo actions.",
    unused_settings=("fem_decay",),
)  # fmt: skip
GAIFO = Method(
    "gaifo", "GAIfO", False, "gaifo_evaluate.json", "gaifo.json",
    seed_params=("adversarial.seed",), sections=_ADVERSARIAL_SECTIONS, colour="tab:purple",
    adversarial=True, what="Baseline GAIfO: a discriminator on (s, s'), state-only like BCO.",
    unused_settings=("fem_decay",),
)  # fmt: skip
FEM = Method(
    "fem", "FEM", True, "fem_evaluate.json", "fem.json", seed_params=("adversarial.seed",),
    sections=_ADVERSARIAL_SECTIONS, colour="tab:green", adversarial=True,
    what="Baseline FEM: a linear reward on features of (s, a), with the TRUE demo actions.",
    unused_settings=("disc_hidden", "disc_lr", "disc_epochs"),
)  # fmt: skip

SWEPT: dict[str, Method] = {m.name: m for m in (BCO0, BC, BCO_ALPHA, GAIL, GAIFO, FEM)}
"""Every method, in the order of the `sweep:` grid's keys and `bco sweep --methods`."""
EVALUATED: dict[str, Method] = {m.name: m for m in (BCO0, BC, GAIL, FEM, GAIFO)}
"""Methods with one final evaluation per domain, in the order the report lists them."""
ADVERSARIAL: dict[str, Method] = {n: m for n, m in EVALUATED.items() if m.adversarial}
"""GAIL, FEM and GAIfO, in the report's order (paper/dvc.yaml's stages are in it too)."""
STUDIED: tuple[str, ...] = tuple(n for n, m in SWEPT.items() if m.adversarial)
"""The study's adversarial baselines in the order paper/dvc.yaml lists their stages."""
PRE_DEMO_SECTIONS = _PRE_DEMO
"""What BCO(0) and BCO(alpha) runs of one domain and seed share: I_pre and the inverse model."""


def label(name: str) -> str:
    """A method's label, or its name when it is not registered."""
    method = EVALUATED.get(name)
    return method.label if method is not None else name
