"""Which settings each stage command takes as flags, in flag order: the command line
(bco.cli.options) and the generated dvc.yaml (bco.pipelines) both read `COMMAND_FLAGS`. The
settings themselves, their types, bounds and help, are bco.settings'."""

from __future__ import annotations

from dataclasses import dataclass

from bco.settings import (
    AdversarialSettings,
    BcoAlphaSettings,
    DemosSettings,
    EvaluateSettings,
    ExploreSettings,
    ImportDemosSettings,
    InverseModelSettings,
    PolicySettings,
    ReferenceSettings,
    Section,
    TrainSettings,
)


@dataclass(frozen=True)
class Flags:
    """Some fields of one section as a command's options, in this order: the command line
    (bco.cli.options) and the generated dvc.yaml (bco.pipelines) both read it."""

    section: str
    """The params section (and the command's keyword argument that receives it)."""
    model: type[Section]
    fields: tuple[str, ...] = ()
    """Which fields, in flag order (empty: every field not in `skip`)."""
    skip: tuple[str, ...] = ()
    renames: tuple[tuple[str, str], ...] = ()
    """(field, flag name) where the flag is not the field's name."""
    in_pipeline: bool = True
    """False: the command line has them, dvc.yaml leaves them at their defaults."""
    label: str = ""
    """Put before each option's help, where the section is not the command's own."""
    slot: str = ""
    """Its placeholder in pipelines.yaml's commands, `<settings:SLOT>` (empty: the section)."""

    @property
    def placeholder(self) -> str:
        return f"<settings:{self.slot or self.section}>"

    def names(self) -> tuple[str, ...]:
        return self.fields or tuple(n for n in self.model.model_fields if n not in self.skip)

    def flag(self, name: str) -> str:
        return "--" + dict(self.renames).get(name, name.replace("_", "-"))


_TRAINING = tuple(TrainSettings.model_fields)
_BCO_ALPHA_LOOP = ("max_iterations", "patience", "eval_episodes", "judge")
_BCO_ALPHA_REFITS = ("refit_max_epochs", "refit_patience", "refit_samples", "seed")
_FINAL = (("episodes", "final-episodes"), ("seed", "final-seed"))
_IDM_REFIT = (
    ("lr", "idm-lr"),
    ("lr_schedule", "idm-lr-schedule"),
    ("batch_size", "idm-batch-size"),
)
_POLICY_REFITS = tuple(n for n in _TRAINING if n != "seed")  # the loop's own seed: refits
_POLICY_RENAMES = (("patience", "policy-patience"), ("ensemble", "policy-ensemble"))

# The pipeline passes the reference with the files it is read from (bco.pipelines), not as a
# settings group: a value that only some domains write has no default to stand for the others.
_REFERENCE = Flags("reference", ReferenceSettings, in_pipeline=False)

COMMAND_FLAGS: dict[str, tuple[Flags, ...]] = {
    "demos": (Flags("demos", DemosSettings, skip=("used", "source")),),
    "demos import": (Flags("import_demos", ImportDemosSettings),),
    "explore": (
        Flags("explore", ExploreSettings),
        Flags(
            "inverse_model",
            InverseModelSettings,
            ("agent_features",),
            label="With --strategy auto, the coverage's: ",
            slot="coverage",
        ),
    ),
    "fit-inverse-model": (Flags("inverse_model", InverseModelSettings),),
    "behavioral-clone": (Flags("policy", PolicySettings),),
    "evaluate": (Flags("evaluate", EvaluateSettings), _REFERENCE),
    "bc": (Flags("policy", PolicySettings, skip=("weighting", "drop_fraction")),),
    "bco-alpha": (
        Flags("bco_alpha", BcoAlphaSettings, ("alpha",), slot="alpha"),
        Flags("bco_alpha", BcoAlphaSettings, _BCO_ALPHA_LOOP, slot="loop"),
        Flags(
            "evaluate", EvaluateSettings, renames=_FINAL, label="Final evaluation: ", slot="final"
        ),
        Flags(
            "policy", PolicySettings, _POLICY_REFITS, renames=_POLICY_RENAMES, slot="policy_refits"
        ),
        Flags(
            "inverse_model",
            InverseModelSettings,
            tuple(name for name, _ in _IDM_REFIT),
            renames=_IDM_REFIT,
            label="Inverse model refits: ",
            slot="inverse_model_refits",
        ),
        Flags("bco_alpha", BcoAlphaSettings, _BCO_ALPHA_REFITS, slot="refits"),
        Flags("policy", PolicySettings, ("weighting", "drop_fraction"), slot="weighting"),
        Flags(
            "bco_alpha",
            BcoAlphaSettings,
            ("max_post_interactions", "target_score"),
            in_pipeline=False,
        ),
        _REFERENCE,
    ),
    "imitate": (Flags("adversarial", AdversarialSettings),),
}
"""Each stage command's settings options; the first group of `bco-alpha` is its --alpha."""
