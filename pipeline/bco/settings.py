"""Every setting of every stage, declared once: type, bound, choices, default and help.

Each section model is at once a section of params.yaml (`bco check-params` validates the file
with them), the source of a command's options and `--help` (bco.cli.options), what the
generated dvc.yaml passes to each command (bco.pipelines) and what the cores and the sweep
cells take. A field's docstring is its help text. params.yaml's `defaults:` must equal these
defaults value by value (tests/test_settings.py), so a stand-alone `bco <stage>` with no flags
runs as `dvc repro` does.
"""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal, get_args

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    field_validator,
)

from bco import zoo
from bco.activations import ACTIVATIONS
from bco.errors import BcoError
from bco.methods import SWEPT
from bco.seeds import EVALUATION_SEED

SEED_MAX = 2**31 - 1
"""Seeds stay below 2**31, so seed + episode index fits every integer type a seed passes through
(gymnasium, numpy, parquet's int64)."""
MANY = 10**6
"""Episodes, epochs, iterations: more than any run needs, far from overflow."""
STEPS_MAX = 10**8
"""Environment steps of one run; beyond it the transitions would not fit in memory."""
BIG = 10**10
"""Interaction budgets (generator steps, post-demo interactions)."""
HIDDEN_MAX = 16_384
"""Units of one hidden layer: a 16k x 16k layer is already 1 GiB of float32 weights."""
ENSEMBLE_MAX = 32
"""Most members of an inverse-model ensemble."""

Seed = Annotated[int, Field(ge=0, le=SEED_MAX)]
Count = Annotated[int, Field(ge=1, le=MANY)]
Steps = Annotated[int, Field(ge=1, le=STEPS_MAX)]
Budget = Annotated[int, Field(ge=1, le=BIG)]
Batch = Annotated[int, Field(ge=1, le=10**7)]
LearningRate = Annotated[float, Field(gt=0, le=10.0, allow_inf_nan=False)]
Fraction = Annotated[float, Field(gt=0, lt=1, allow_inf_nan=False)]
Share = Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)]
Alpha = Annotated[float, Field(gt=0, le=100.0, allow_inf_nan=False)]

Activation = Literal[tuple(ACTIVATIONS)]  # type: ignore[valid-type]
StdHead = Literal["fixed", "input"]
InverseForm = Literal["direct", "forward"]
ActionPrior = Literal["uniform", "demos"]
Weighting = Literal["none", "confidence", "drop"]
Judge = Literal["shared", "fresh"]
RewardSign = Literal["positive", "negative"]
Against = Literal["auto", "expert", "demonstrator"]
ExpertActions = Literal["mode", "sampled"]
LrSchedule = Literal["constant", "cosine"]
ExploreStrategy = Literal["fixed", "auto"]
EXPLORE_FIXED, EXPLORE_AUTO = get_args(ExploreStrategy)
DemoFormat = Literal["auto", "mcap", "lerobot", "minari", "d4rl", "imitation", "sb3", "table"]
SweptMethod = Literal[tuple(SWEPT)]  # type: ignore[valid-type]


def choices(kind: Any) -> tuple[str, ...]:
    """The values of a Literal choice type, in declared order."""
    return get_args(kind)


def hidden_sizes(text: Any) -> tuple[int, ...]:
    """Hidden layer sizes from '100,100' ('linear', 'none' or '': a linear model)."""
    text = str(text).strip().lower()
    if text in ("linear", "none", ""):
        return ()
    parts = [p.strip() for p in text.split(",")]
    if not all(p.isdigit() and 0 < int(p) <= HIDDEN_MAX for p in parts):
        raise ValueError(f"must be 'linear' or layer sizes of 1..{HIDDEN_MAX} such as 100,100")
    return tuple(int(p) for p in parts)


def _hidden(value: Any) -> str:
    text = str(value).strip().lower()
    hidden_sizes(text)
    return text


def _features(value: Any) -> str:
    from bco.envs import parse_indices  # the syntax only: the environment checks the range

    text = str(value).strip()
    if text.lower() == "all":
        return "all"
    # Names stand for a Dict observation's keys: the environment checks them, with the range
    numbers = ",".join(p for p in text.split(",") if not _KEY_NAME.match(p.strip()))
    if numbers:
        try:
            parse_indices(numbers, obs_dim=10**6)
        except BcoError as exc:
            raise ValueError(str(exc)) from None
    return text


_KEY_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*$")
Hidden = Annotated[str, BeforeValidator(_hidden)]
Features = Annotated[str, BeforeValidator(_features)]


class Section(BaseModel):
    """A frozen block of settings: unknown keys refused, field docstrings as help."""

    model_config = ConfigDict(
        extra="forbid", frozen=True, use_attribute_docstrings=True, validate_default=True
    )

    @field_validator("*", mode="before")
    @classmethod
    def _no_booleans(cls, value: Any) -> Any:
        # YAML's true/false would pass as 1/0 for a number, silently.
        if isinstance(value, bool):
            raise ValueError("expected a value of the setting's type, not true/false")
        return value


class DemosSettings(Section):
    """The demonstrations: recorded from the domain's expert, or imported from `source`."""

    episodes: Count = 10
    """Number of demonstrated trajectories to record."""
    used: Count = 10
    """Demo trajectories BCO(0), BC and the tool's BCO(alpha) learn from (the first ones)."""
    max_transitions: Steps | None = None
    """Keep only the first N transitions of each trajectory (default: all)."""
    seed: Seed = 100
    """Episode i starts from reset(seed + i)."""
    actions: ExpertActions = "mode"
    """How the expert acts while recorded: its policy's mode (the paper's demonstrations), or
    `sampled` from its policy, for a noisier demonstrator (each episode's draws from its seed)."""
    source: str | None = None
    """A demo file or folder recorded elsewhere (any format of `bco demos import`): the
    pipeline imports it instead of recording demos from an expert (params.yaml only)."""


class ImportDemosSettings(Section):
    """How `bco demos import` reads a dataset recorded elsewhere."""

    format: DemoFormat = "auto"
    """The dataset's format; auto: detected from its layout and content."""
    obs_indices: Features = "all"
    """The recorded state's features that form the environment's observation, in order
    (0-9 keeps the first ten: another layout or gym version); 'all'."""
    obs_keys: str = ""
    """Dict observations: the keys to flatten, in order (default: every key, sorted, as
    gymnasium's FlattenObservation does)."""
    obs_columns: str = "observation.state"
    """Tables and LeRobot: the columns that form the state, in order (numbers or lists)."""
    action_columns: str = "action"
    """Tables and LeRobot: the action columns, where present (the withheld actions)."""
    reward_column: str = "next.reward"
    """Tables and LeRobot: the reward column, where present."""
    episode_column: str = "episode_index"
    """Tables and LeRobot: the column numbering the episodes."""
    topic: str = "/state"
    """MCAP: the topic whose JSON messages hold the states."""
    fields: str = "state"
    """MCAP: the message fields that form the state, in order (dotted paths for nested ones)."""
    episode_field: str = "episode"
    """MCAP: the field numbering the episodes; '' to split by --split-gap."""
    split_gap: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.0
    """MCAP without an episode field: a new episode after this many seconds."""


class ReferenceSettings(Section):
    """What scores are measured against where the domain has no bco expert."""

    against: Against = "auto"
    """What a score of 1 is: the expert (its summary, given or the domain's committed one), the
    demonstrator (its return: the demos' rewards or --demonstrator-return), or auto (the expert
    where there is a summary, else the demonstrator)."""

    demonstrator_return: Annotated[float, Field(allow_inf_nan=False)] | None = None
    """The demonstrator's mean episode return, where the demos carry no rewards: scores are
    then reported as the share of it, (R - R_random) / (R_demo - R_random)."""


class ExploreSettings(Section):
    """Pre-demonstration interaction, I_pre."""

    steps: Steps = 1000
    """Number of environment interactions, |I_pre| (strategy auto adds its probes)."""
    seed: Seed = 0
    """Random seed; same seed and inputs, same bytes."""
    action_repeat: Annotated[int, Field(ge=1, le=1000)] = 1
    """Hold each random action for this many steps (1: a new one every step, the paper's);
    longer holds carry the agent farther from its start states."""
    noise_exponent: Annotated[float, Field(ge=0, le=3, allow_inf_nan=False)] = 0.0
    """Temporal correlation of the random actions: colored noise with power spectrum 1/f^beta,
    uniform marginals (0: independent draws, the paper's; 1: pink; 2: red)."""
    min_amplitude: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = 1.0
    """Continuous actions: each episode's random actions are scaled about the middle of the
    action range by the episode's own draw from U(min_amplitude, 1) (1: the full range in
    every episode, the paper's); below 1, slow and near-still motion is explored too."""
    strategy: ExploreStrategy = "auto"
    """auto: first probes of candidate explorations, each scored by how near it comes to the
    demonstrated transitions, then the steps on the best one (or the best two mixed, where
    mixing comes nearer; held or colored actions must come 10% nearer than independent draws);
    auto reads the demo states, never their actions. fixed: the random policy the three
    settings above describe (at their defaults the paper's)."""
    probe_share: Annotated[float, Field(ge=0.05, le=1, allow_inf_nan=False)] = 0.5
    """With strategy auto: probes of probe_share x steps interactions in all, spread over
    the candidates, before the steps (counted in |I_pre|, and kept in the data)."""
    probe_episodes: Annotated[int, Field(ge=1, le=1000)] = 10
    """With strategy auto: at most this many episodes' worth of steps in each candidate's
    probe (where the environment has a step limit)."""


class TrainSettings(Section):
    """Maximum-likelihood training with Adam and early stopping on a held-out split."""

    hidden: Hidden = "32,32"
    """Hidden layer sizes, comma-separated; 'linear' for a linear model."""
    activation: Activation = "leaky_relu"
    """Activation of the hidden layers."""
    lr: LearningRate = 1e-3
    """Adam's learning rate."""
    lr_schedule: LrSchedule = "constant"
    """constant (the paper's), or cosine: from lr down to 0 over max_epochs, step by step; a
    large dataset then learns in fewer epochs than at a constant rate."""
    batch_size: Batch = 64
    """Minibatch size."""
    max_epochs: Count = 1000
    """Upper bound on training epochs."""
    patience: Count = 30
    """Stop after this many epochs without a better validation loss."""
    val_fraction: Fraction = 0.3
    """Share of the data held out for early stopping (the paper's 70/30 split)."""
    seed: Seed = 0
    """Random seed; same seed and inputs, same bytes."""
    ensemble: Annotated[int, Field(ge=1, le=ENSEMBLE_MAX)] = 1
    """Models fitted alike from other seeds (1: one, the paper's). Inverse models label by their
    mixture, whose spread adds to the uncertainty; policies act by their mean action."""


class _AgentFeatures(Section):
    agent_features: Features = "all"
    """Agent-specific observation indices the inverse model sees (0,1,6-7) or 'all'."""


# Base order puts agent_features first and std_head last: the command's flag order.
class InverseModelSettings(TrainSettings, _AgentFeatures):
    """The inverse dynamics model M(a | s, s')."""

    hidden: Hidden = "100,100"
    """Hidden layer sizes, comma-separated; 'linear' for a linear model."""
    form: InverseForm = "direct"
    """direct: a classifier of the transition, M(a | s, s') (the paper's). forward (discrete
    actions): a Gaussian forward model p(s' - s | s, a), one mean per action, fitted to the
    exploration by maximum likelihood and inverted by Bayes' rule under a uniform prior over
    the actions: its fit learns from the whole change of every explored transition, not only
    from which action caused it."""
    prior: ActionPrior = "uniform"
    """The action prior a forward model's labels are inferred under. uniform: the paper's.
    demos: the demonstrator's action frequencies, fitted with the scale and tails of the
    model's errors to the demo transitions being labelled, by expectation-maximisation of their
    likelihood with the model held fixed (form forward, ensemble 1)."""
    std_head: StdHead = "fixed"
    """Continuous actions: 'fixed' std (the paper's) or 'input' (per-input std, the audit's
    uncertainty)."""


class PolicySettings(TrainSettings):
    """The cloned policy pi(a | s)."""

    weighting: Weighting = "none"
    """How each inferred label counts in cloning: none (the paper's), its confidence, or drop
    the --drop-fraction most uncertain."""
    drop_fraction: Share = 0.1
    """Share of labels `--weighting drop` leaves out."""


class EvaluateSettings(Section):
    """How a policy is scored."""

    episodes: Count = 100
    """Evaluation episodes (the paper used 5000)."""
    seed: Seed = EVALUATION_SEED
    """Episode i starts from reset(seed + i)."""


class BcoAlphaSettings(Section):
    """BCO(alpha): the post-demonstration improvement loop."""

    alpha: Alpha = 0.004
    """Post-demo interactions per iteration, as a share of |I_pre|."""
    demo_counts: list[Count] = [10]
    """Table 1's demo counts (paper/dvc.yaml); empty: no Table 1 runs for the domain."""
    max_iterations: Count = 30
    """Iteration budget."""
    patience: Count = 15
    """Stop after this many iterations without a better score."""
    eval_episodes: Count = 20
    """Episodes judging each iteration."""
    judge: Judge = "shared"
    """Judging episodes' start states: 'shared' (the same ones every iteration, so two
    iterations' scores differ by their policies) or 'fresh' (new ones every iteration)."""
    refit_max_epochs: Count = 100
    """Epoch bound of each refit (IDM and policy), continuing from the previous weights."""
    refit_patience: Count = 5
    """Early-stopping patience of refits."""
    refit_samples: Annotated[int, Field(ge=0, le=BIG)] = 0
    """Samples per epoch of the inverse model's refits, a fresh draw each epoch (0: every
    sample)."""
    seed: Seed = 0
    """Training seed of iteration 0; iteration i refits with seed + i."""
    max_post_interactions: Annotated[int, Field(ge=0, le=BIG)] = 0
    """Post-demo interaction budget (0: none)."""
    target_score: Annotated[float, Field(allow_inf_nan=False)] = 0.0
    """Stop once an iteration scores this (normalized; 0: never)."""


class ExpertSettings(Section):
    """A TRPO expert (`bco expert train`); the TRPO settings are an rl-zoo3 block."""

    seed: Seed = 0
    """Training seed; expert and random returns are measured on seeds derived from it."""
    hyperparams: dict[str, Any]
    """rl-zoo3 block: n_timesteps, policy, n_envs, normalize, and TRPO's own arguments."""
    stop_at_return: Annotated[float, Field(allow_inf_nan=False)] | None = None
    """Stop once the mean training return of the last 100 episodes reaches this."""
    checkpoint_every: Annotated[int, Field(ge=0, le=BIG)] = 0
    """Export the current actor every N steps (0: never)."""
    eval_episodes: Count = 100
    """Episodes for the expert's and the random policy's returns."""

    @field_validator("hyperparams")
    @classmethod
    def _trpo_settings(cls, value: dict[str, Any]) -> dict[str, Any]:
        return zoo.check_block(value)


class AdversarialSettings(Section):
    """One run of GAIL, GAIfO or FEM (paper/params.yaml); the generator is the expert's block."""

    timesteps: Budget = 100_000
    """Generator environment steps (the budget)."""
    eval_every: Budget = 5_000
    """A learning-curve point every N steps."""
    eval_episodes: Count = 10
    """Episodes per learning-curve point."""
    disc_hidden: Hidden = "100,100"
    """Discriminator hidden sizes (gail, gaifo)."""
    disc_lr: LearningRate = 3e-4
    """Discriminator Adam learning rate."""
    disc_epochs: Count = 1
    """Discriminator passes over each rollout."""
    fem_decay: Share = 0.9
    """FEM: weight of past rollouts' feature means in the policy's running expectations."""
    reward_sign: RewardSign = "positive"
    """positive: reward surviving (termination = failure); negative: ending."""
    reward_features: Features = "all"
    """Observation indices the reward sees, e.g. 0-26; 'all'."""
    seed: Seed = 0
    """Seed of the generator, the reward model and the curve's episodes."""


SWEPT_METHODS = choices(SweptMethod)
DEMO_FORMATS = choices(DemoFormat)
