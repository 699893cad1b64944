"""Exploration's settings: the paper's uniform random exploration at their defaults; held
actions and colored noise that carry the agent farther, with the same determinism."""

from __future__ import annotations

import numpy as np

from bco import io
from bco.envs import ActionSpace, EnvSpec, colored_actions
from bco.settings import ExploreSettings
from bco.stages.explore import explore


def _explore(env: str, steps: int, seed: int, repeat: int, workers: int = 1, exponent: float = 0.0):
    settings = ExploreSettings(
        steps=steps, seed=seed, action_repeat=repeat, noise_exponent=exponent
    )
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


def test_colored_noise_keeps_uniform_marginals_and_correlates_in_time():
    """The known answer: the normal CDF of Gaussian colored noise is uniform at every step,
    whatever its spectrum. Over 200 episodes of 200 steps each quarter of Pendulum's range
    held 0.242-0.260 of the pink actions, each of 3 discrete actions 0.324-0.342; the lag-1
    autocorrelation of one episode was 0.54-0.85 for pink noise (seeds 0-19), -0.15-0.14 for
    the paper's independent draws."""
    space = ActionSpace(kind="continuous", low=(-2.0,), high=(2.0,))
    pink = [colored_actions(space, np.random.default_rng(s), 200, 1.0)[:, 0] for s in range(200)]
    quarters = np.histogram(np.concatenate(pink), bins=4, range=(-2, 2))[0] / (200 * 200)
    assert np.all(np.abs(quarters - 0.25) < 0.03)
    assert min(np.corrcoef(a[:-1], a[1:])[0, 1] for a in pink[:20]) > 0.3
    discrete = ActionSpace(kind="discrete", n=3)
    draws = np.concatenate(
        [colored_actions(discrete, np.random.default_rng(s), 200, 1.0) for s in range(200)]
    )
    assert np.all(np.abs(np.bincount(draws, minlength=3) / len(draws) - 1 / 3) < 0.03)


def test_pink_exploration_reaches_farther_along_mountaincar(tmp_path):
    """Over seeds 0-9 the 2000-step position span was 0.36-0.74 for the paper's exploration and
    0.91-1.54 for pink noise (exponent 1); the same bytes with 1 or 2 workers."""
    span = {
        b: [np.ptp(_explore("MountainCar-v0", 2000, s, 1, exponent=b).obs[:, 0]) for s in range(5)]
        for b in (0.0, 1.0)
    }
    assert min(span[1.0]) > max(span[0.0])
    for workers in (1, 2):
        t = _explore("Pendulum-v1", 4500, 3, 1, workers=workers, exponent=1.0)
        io.write_transitions(tmp_path / f"w{workers}.parquet", t)
    assert (tmp_path / "w1.parquet").read_bytes() == (tmp_path / "w2.parquet").read_bytes()
    assert t.meta["noise_exponent"] == 1.0


def _amplitude(env: str, steps: int, seed: int, min_amplitude: float, workers: int = 1):
    settings = ExploreSettings(steps=steps, seed=seed, min_amplitude=min_amplitude)
    return explore(EnvSpec(env), settings, workers=workers)


def test_each_episode_keeps_its_own_amplitude():
    """Pendulum's torques lie in [-2, 2] and its episodes are 200 steps: the largest of 200
    uniform draws of an episode scaled by a is within 1% of 2a with probability 1 - 0.99^200.
    At amplitude 1 every episode spans the range; from U(0, 1) some span under half of it;
    from U(0.5, 1) none spans less than half."""

    def spans(min_amplitude: float) -> np.ndarray:
        t = _amplitude("Pendulum-v1", 4000, 2, min_amplitude)
        return np.array([np.abs(t.actions[t.episode_index == e]).max() for e in range(20)])

    assert spans(1.0).min() > 1.95
    low = spans(0.0)
    assert (low <= 2.0).all() and (low < 1.0).sum() >= 3 and np.ptp(low) > 1.0
    assert spans(0.5).min() > 0.98


def test_amplitude_explores_near_still_arms_and_is_independent_of_workers(tmp_path):
    """The known answer: Reacher's arm under full-range random torques is rarely still. Over
    seeds 0-9 the share of 1000 transitions with both joint speeds below 1 rad/s was
    0.029-0.049 at amplitude 1 and 0.108-0.241 with each episode's amplitude from U(0, 1)."""
    still = {
        m: [
            np.mean(np.abs(_amplitude("Reacher-v5", 1000, s, m).obs[:, 6:8]).max(axis=1) < 1.0)
            for s in range(5)
        ]
        for m in (1.0, 0.0)
    }
    assert min(still[0.0]) > max(still[1.0])
    for workers in (1, 2):
        t = _amplitude("Pendulum-v1", 4500, 3, 0.0, workers=workers)
        io.write_transitions(tmp_path / f"w{workers}.parquet", t)
    assert (tmp_path / "w1.parquet").read_bytes() == (tmp_path / "w2.parquet").read_bytes()
    assert t.meta["min_amplitude"] == 0.0


def test_amplitude_of_discrete_actions_is_refused(cli, tmp_path):
    out = tmp_path / "e.parquet"
    r = cli("explore", "--steps", "10", "--min-amplitude", "0.5", "--out", str(out))
    assert r.code == 2 and r.err.count("\n") == 1
    assert "explore.min_amplitude 0.5 scales continuous actions" in r.err and not out.exists()
