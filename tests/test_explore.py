"""Exploration's action repeat: the paper's uniform random exploration at 1, held actions that
carry the agent farther at more, with the same determinism."""

from __future__ import annotations

import numpy as np

from bco import io
from bco.envs import EnvSpec
from bco.settings import ExploreSettings
from bco.stages.explore import explore


def _explore(env: str, steps: int, seed: int, repeat: int, workers: int = 1):
    settings = ExploreSettings(steps=steps, seed=seed, action_repeat=repeat)
    return explore(EnvSpec(env), settings, workers=workers)


def test_repeat_one_is_the_papers_exploration(tmp_path):
    io.write_transitions(tmp_path / "a.parquet", _explore("CartPole-v1", 600, 3, 1))
    default = explore(EnvSpec("CartPole-v1"), ExploreSettings(steps=600, seed=3))
    io.write_transitions(tmp_path / "b.parquet", default)
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "b.parquet").read_bytes()


def test_each_action_is_held_for_its_repeat_and_drawn_from_the_same_stream():
    once = _explore("Pendulum-v1", 400, 5, 1)  # Pendulum: 200-step episodes, never early
    held = _explore("Pendulum-v1", 400, 5, 4)
    for episode in range(2):
        rows = held.episode_index == episode
        actions = held.actions[rows].reshape(50, 4, -1)
        assert (actions == actions[:, :1]).all()  # four steps each
        first = once.actions[once.episode_index == episode][:50]
        np.testing.assert_array_equal(actions[:, 0], first)  # the paper's draws, in order
    assert held.meta["action_repeat"] == 4 and "action_repeat" not in once.meta


def test_repeat_is_independent_of_workers(tmp_path):
    for workers in (1, 2):
        t = _explore("CartPole-v1", 4500, 7, 8, workers=workers)
        io.write_transitions(tmp_path / f"w{workers}.parquet", t)
    assert (tmp_path / "w1.parquet").read_bytes() == (tmp_path / "w2.parquet").read_bytes()


def test_held_actions_reach_farther_along_mountaincar():
    """The known answer: random actions every step barely leave the valley floor; held ones
    swing the car up the hills. Over seeds 0-9 the 2000-step position span was 0.36-0.74 at
    repeat 1 and 0.88-1.69 at repeat 8: every held run spans more than any unheld one."""
    span = {
        r: [np.ptp(_explore("MountainCar-v0", 2000, s, r).obs[:, 0]) for s in range(5)]
        for r in (1, 8)
    }
    assert min(span[8]) > max(span[1])
