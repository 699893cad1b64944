"""rl-zoo3 hyperparameter blocks: which keys TRPO takes, and which experts bco can export.

A block is checked where params files are checked (`check-params`, `bco expert train`), so that
a setting the export cannot carry is refused before hours of training, not after.
"""

from __future__ import annotations

from typing import Any

ZOO_KEYS = {"n_timesteps", "n_envs", "normalize", "policy", "policy_kwargs"}
"""Keys of an rl-zoo3 block that are not constructor arguments of the algorithm."""

EXPORTABLE_POLICIES = ("MlpPolicy",)
"""SB3 policies whose actor bco's safetensors model can hold: an MLP on the flat state."""

ACTIVATIONS = ("relu", "tanh")
"""policy_kwargs activation_fn values an exported expert can use."""

TRPO_ARGUMENTS = (
    "_init_setup_model", "batch_size", "cg_damping", "cg_max_steps", "device", "gae_lambda",
    "gamma", "learning_rate", "line_search_max_iter", "line_search_shrinking_factor",
    "n_critic_updates", "n_steps", "normalize_advantage", "policy", "policy_kwargs",
    "rollout_buffer_class", "rollout_buffer_kwargs", "sde_sample_freq", "seed",
    "stats_window_size", "sub_sampling_factor", "target_kl", "tensorboard_log", "use_sde",
    "verbose",
)  # fmt: skip
"""sb3-contrib TRPO's constructor arguments but `env`, at the locked release (a test compares
them with its signature). Written out because importing sb3-contrib loads torch: seconds that
every params check, the first stage of each `dvc repro`, would spend to read 25 names."""

TRPO_KEYS = frozenset(TRPO_ARGUMENTS) | ZOO_KEYS
"""What an rl-zoo3 block for TRPO may hold."""


def check_block(value: dict[str, Any]) -> dict[str, Any]:
    """Refuse, in one line, a block TRPO would not take or bco could not export."""
    if "n_timesteps" not in value:
        raise ValueError("an rl-zoo3 block needs n_timesteps")
    unknown = sorted(set(value) - TRPO_KEYS)
    if unknown:
        raise ValueError(f"not TRPO settings: {unknown}")
    if value.get("use_sde"):
        raise ValueError(
            "use_sde: true cannot be exported: bco's expert is a Gaussian policy with a "
            "state-independent std, gSDE's noise depends on the state; remove use_sde "
            "(and sde_sample_freq)"
        )
    policy = value.get("policy", EXPORTABLE_POLICIES[0])
    if policy not in EXPORTABLE_POLICIES:
        raise ValueError(f"policy {policy!r} cannot be exported; use one of {EXPORTABLE_POLICIES}")
    kwargs = value.get("policy_kwargs", {})
    if not isinstance(kwargs, dict):
        raise ValueError("policy_kwargs must be a mapping (rl-zoo3's Python text is not read)")
    if kwargs.get("activation_fn", ACTIVATIONS[0]) not in ACTIVATIONS:
        raise ValueError(f"policy_kwargs.activation_fn must be one of {ACTIVATIONS}")
    if kwargs.get("squash_output") or kwargs.get("full_std") is False:
        raise ValueError("policy_kwargs squash_output and full_std: false cannot be exported")
    return value
