"""Recording expert demos: the expert acts by its mode (the paper's demonstrations) or by
samples from its policy, each reproducible from the seed."""

from __future__ import annotations

import numpy as np

from bco import io
from bco.settings import DemosSettings
from bco.stages.demos import record_demos

from .conftest import REPO


def test_a_sampling_expert_records_other_reproducible_demos():
    expert = io.read_model(REPO / "data/experts/reacher/policy.safetensors", role="expert")
    settings = {"episodes": 2, "seed": 7, "max_transitions": 20}
    mode, mode_actions = record_demos(expert, DemosSettings(**settings))
    sampled, sampled_actions = record_demos(expert, DemosSettings(**settings, actions="sampled"))
    again, again_actions = record_demos(expert, DemosSettings(**settings, actions="sampled"))
    np.testing.assert_array_equal(sampled.obs, again.obs)
    np.testing.assert_array_equal(sampled_actions.actions, again_actions.actions)
    # the same start states, then the samples' own course: the mode's every action differs
    np.testing.assert_array_equal(sampled.obs[sampled.frame_index == 0],
                                  mode.obs[mode.frame_index == 0])  # fmt: skip
    assert np.all(np.any(sampled_actions.actions != mode_actions.actions, axis=1))
    # the mode is the expert's greedy action in every recorded state; samples are not
    greedy = expert.greedy(expert.forward(expert.features(mode.obs[mode.frame_index < 20])))
    np.testing.assert_allclose(mode_actions.actions, greedy, atol=1e-5)  # batch sizes differ
    assert sampled.meta["expert_actions"] == "sampled" and "expert_actions" not in mode.meta
