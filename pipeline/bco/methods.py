"""The method registry: every method the study compares, with what the report, the sweeps and
the figures need to know of it (label, whether it reads true actions, its files and stages)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Method:
    """One method of the comparison."""

    name: str
    """Short name: file names, sweep cells, plot keys."""
    label: str
    """How tables and figures name it."""
    uses_true_actions: bool
    """Whether it reads the demonstrator's withheld actions (BCO never does)."""
    evaluation_metrics: str
    """Metrics file of its final evaluation, under data/<domain>/metrics/."""
    training_metrics: str | None
    """Metrics file of its training (interaction counts), if it has one."""
    seed_params: tuple[str, ...]
    """Params under domains.<d> that a seed sweep sets together (the last names the seed)."""
    colour: str
    """Matplotlib colour in the figures."""
    adversarial: bool = False
    """Learns a reward and optimises it with TRPO (GAIL, GAIfO, FEM)."""


BCO0 = Method(
    "bco0",
    "BCO(0)",
    False,
    "evaluate.json",
    "inverse_model.json",
    ("explore.seed", "inverse_model.seed", "policy.seed"),
    "black",
)
BC = Method("bc", "BC", True, "bc_evaluate.json", "bc.json", ("policy.seed",), "tab:grey")
GAIL = Method(
    "gail",
    "GAIL",
    True,
    "gail_evaluate.json",
    "gail.json",
    ("adversarial.seed",),
    "tab:red",
    adversarial=True,
)
FEM = Method(
    "fem",
    "FEM",
    True,
    "fem_evaluate.json",
    "fem.json",
    ("adversarial.seed",),
    "tab:green",
    adversarial=True,
)
GAIFO = Method(
    "gaifo",
    "GAIfO",
    False,
    "gaifo_evaluate.json",
    "gaifo.json",
    ("adversarial.seed",),
    "tab:purple",
    adversarial=True,
)

EVALUATED: dict[str, Method] = {m.name: m for m in (BCO0, BC, GAIL, FEM, GAIFO)}
"""Methods with one final evaluation per domain, in the order the report lists them."""
ADVERSARIAL: dict[str, Method] = {n: m for n, m in EVALUATED.items() if m.adversarial}


def label(name: str) -> str:
    """A method's label, or its name when it is not registered."""
    method = EVALUATED.get(name)
    return method.label if method is not None else name
