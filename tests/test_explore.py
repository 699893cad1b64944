"""Exploration's settings: the paper's uniform random exploration at their defaults; held
actions and colored noise that carry the agent farther, with the same determinism."""

from __future__ import annotations

import numpy as np
import pytest

from bco import io
from bco.envs import ActionSpace, EnvSpec, colored_actions
from bco.errors import BcoError
from bco.settings import ExploreSettings
from bco.stages.explore import (
    CORRELATED_MARGIN,
    best_candidate,
    candidate_label,
    candidates,
    explore,
    planned_steps,
    score_candidates,
)
from bco.types import Demos, RandomExploration, Transitions


def _explore(env: str, steps: int, seed: int, repeat: int, workers: int = 1, exponent: float = 0.0):
    settings = ExploreSettings(
        strategy="fixed", steps=steps, seed=seed, action_repeat=repeat, noise_exponent=exponent
    )
    return explore(EnvSpec(env), settings, workers=workers)


def test_repeat_one_is_the_papers_exploration(tmp_path):
    io.write_transitions(tmp_path / "a.parquet", _explore("CartPole-v1", 600, 3, 1))
    default = explore(EnvSpec("CartPole-v1"), ExploreSettings(strategy="fixed", steps=600, seed=3))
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
    settings = ExploreSettings(
        strategy="fixed", steps=steps, seed=seed, min_amplitude=min_amplitude
    )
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
    r = cli("explore", "--steps", "10", "--strategy", "fixed", "--min-amplitude", "0.5",
            "--out", str(out))  # fmt: skip
    assert r.code == 2 and r.err.count("\n") == 1
    assert "explore.min_amplitude 0.5 scales continuous actions" in r.err and not out.exists()


def _as_demos(t: Transitions) -> Demos:
    """An exploration's visited states as state-only demos (one trajectory per episode)."""
    frames = []
    for e in np.unique(t.episode_index):
        rows = t.episode_index == e
        frames.append(np.concatenate([t.obs[rows], t.next_obs[rows][-1:]]))
    n = sum(map(len, frames))
    return Demos(
        env=t.env,
        episode_index=np.concatenate([np.full(len(f), i) for i, f in enumerate(frames)]),
        frame_index=np.concatenate([np.arange(len(f)) for f in frames]),
        obs=np.concatenate(frames),
        terminated=np.zeros(n, bool),
        truncated=np.zeros(n, bool),
    )


def _cloud(centre: float, n: int, seed: int) -> Transitions:
    """n transitions whose states lie about `centre` in every Pendulum observation dimension."""
    rng = np.random.default_rng(seed)
    obs = (centre + rng.normal(size=(n, 3))).astype(np.float32)
    nxt = (obs + 0.1 * rng.normal(size=(n, 3))).astype(np.float32)
    zeros = np.zeros(n, bool)
    return Transitions(
        env=EnvSpec("Pendulum-v1").describe(),
        episode_index=np.zeros(n, np.int64),
        frame_index=np.arange(n),
        obs=obs,
        actions=np.zeros((n, 1), np.float32),
        next_obs=nxt,
        rewards=np.zeros(n, np.float32),
        terminated=zeros,
        truncated=zeros,
        policy=["random"] * n,
    )


def test_candidates_are_scored_by_how_close_the_demo_transitions_are():
    """The known answer: demos drawn where one candidate explored are covered by it and by no
    other; demos drawn half where each of two explored are covered best by the two mixed."""
    pool = [RandomExploration(), RandomExploration(action_repeat=4), RandomExploration(2, 1.0)]
    probes = [_cloud(0.0, 400, 1), _cloud(6.0, 400, 2), _cloud(-6.0, 400, 3)]
    demo = _cloud(6.0, 300, 4)
    scores, mixture = score_candidates(pool, probes, demo.obs, demo.next_obs, [0, 1, 2])
    coverage = [s.coverage for s in scores]
    assert coverage[1] > 0.95 and coverage[0] < 0.05 and coverage[2] < 0.05
    assert scores[1].demo_distance < scores[0].demo_distance and mixture is None
    assert [s.steps for s in scores] == [400, 400, 400]

    half = [_cloud(0.0, 150, 5), _cloud(-6.0, 150, 6)]
    obs = np.concatenate([h.obs for h in half])
    nxt = np.concatenate([h.next_obs for h in half])
    scores, mixture = score_candidates(pool, probes, obs, nxt, [0, 1, 2])
    assert mixture is not None and mixture[1] in (0, 2)
    assert mixture[0] < 0.7 * min(s.demo_distance for s in scores)


def test_actions_correlated_in_time_must_come_nearer_by_the_margin():
    """The known answer: probes from one distribution come about equally near demos drawn
    from it, the independent draws' ahead on some seeds and behind on others. The independent
    candidate is chosen on every seed: the held actions are nearer by less than the margin."""
    pool = [RandomExploration(action_repeat=4), RandomExploration()]
    demo = _cloud(0.0, 300, 4)
    nearer_held = 0
    for seed in range(8):
        probes = [_cloud(0.0, 400, 10 + seed), _cloud(0.0, 400, 20 + seed)]
        scores, mixture = score_candidates(pool, probes, demo.obs, demo.next_obs, [0, 1, 2])
        held, independent = scores
        assert held.demo_distance > (1 - CORRELATED_MARGIN) * independent.demo_distance
        assert held.rank_distance == held.demo_distance / (1 - CORRELATED_MARGIN)
        assert independent.rank_distance == independent.demo_distance
        assert best_candidate(scores) == 1 and mixture is None
        nearer_held += held.demo_distance < independent.demo_distance
    assert 0 < nearer_held < 8  # the margin, not the distances alone, decided on some seeds
    assert [c.correlated_in_time for c in candidates(EnvSpec("Pendulum-v1").describe())] == [
        False, True, True, True, True, False, True, True, True, True
    ]  # fmt: skip


def _auto(demos: Demos, steps: int, seed: int, workers: int = 1, **probes):
    settings = ExploreSettings(steps=steps, seed=seed, strategy="auto", **probes)
    return explore(EnvSpec(demos.env.env_id), settings, demos=demos, workers=workers)


def test_auto_counts_every_candidate_and_records_its_choice(tmp_path):
    demos = _as_demos(_explore("Pendulum-v1", 1000, 50, 10))
    t = _auto(demos, 6000, 3)
    pool = candidates(t.env)
    # Ten candidates probed with 0.5 x 6000 steps in all, then the 6000 steps: |I_pre| holds both
    assert len(pool) == 10 and len(t) == 9000
    assert planned_steps(t.env, ExploreSettings(steps=6000, strategy="auto")) == 9000
    meta = t.meta
    assert meta["strategy"] == "auto" and meta["steps"] == 6000
    assert [c["label"] for c in meta["candidates"]] == [candidate_label(c) for c in pool]
    assert all(c["steps"] == 300 for c in meta["candidates"])
    best = min(meta["candidates"], key=lambda c: c["rank_distance"])
    assert meta["chosen"][0] == best["label"] and 1 <= len(meta["chosen"]) <= 2
    labels, counts = np.unique(t.policy, return_counts=True)
    rows = dict(zip(labels.tolist(), counts.tolist(), strict=True))
    assert sum(rows.values()) == 9000 and set(rows) == {c["label"] for c in meta["candidates"]}
    assert sum(rows[c] - 300 for c in meta["chosen"]) == 6000  # the steps went to the choice
    io.write_transitions(tmp_path / "t.parquet", t)
    assert io.read_transitions(tmp_path / "t.parquet").meta["chosen"] == meta["chosen"]


def test_a_long_budget_probes_each_candidate_for_whole_episodes_at_most():
    demos = _as_demos(_explore("Pendulum-v1", 400, 50, 1))  # Pendulum: 200-step episodes
    t = _auto(demos, 1000, 3, probe_share=1.0, probe_episodes=1)  # 100 each: under one episode
    assert [c["steps"] for c in t.meta["candidates"]] == [100] * 10 and len(t) == 2000
    t = _auto(demos, 6000, 3, probe_share=1.0, probe_episodes=1)  # 600 each: one episode
    assert [c["steps"] for c in t.meta["candidates"]] == [200] * 10 and len(t) == 8000


def test_auto_is_independent_of_workers(tmp_path):
    demos = _as_demos(_explore("MountainCar-v0", 1000, 50, 10))
    for workers in (1, 2):
        io.write_transitions(tmp_path / f"w{workers}.parquet", _auto(demos, 5000, 7, workers))
    assert (tmp_path / "w1.parquet").read_bytes() == (tmp_path / "w2.parquet").read_bytes()


def test_auto_without_demos_is_refused(cli, tmp_path, monkeypatch):
    """The command looks for the domain's demos where the pipeline writes them; without any,
    one line says what to do. The core refuses to choose without demos too."""
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "e.parquet"
    r = cli("explore", "--steps", "100", "--strategy", "auto", "--out", str(out))
    assert r.code == 2 and r.err.count("\n") == 1
    assert "no data/cartpole/demos.parquet (record demos first" in r.err
    assert not out.exists()
    with pytest.raises(BcoError, match=r"explore\.strategy auto chooses the exploration by the"):
        explore(EnvSpec("CartPole-v1"), ExploreSettings(strategy="auto"))


def test_auto_refuses_demos_it_cannot_score_by_before_any_step():
    info = EnvSpec("CartPole-v1").describe()
    single = Demos(env=info, episode_index=np.arange(3), frame_index=np.zeros(3, np.int64),
                   obs=np.zeros((3, 4), np.float32), terminated=np.zeros(3, bool),
                   truncated=np.zeros(3, bool))  # fmt: skip
    with pytest.raises(BcoError, match="the demos hold no transitions"):
        explore(EnvSpec("CartPole-v1"), ExploreSettings(strategy="auto"), demos=single)
    other = _as_demos(_explore("MountainCar-v0", 300, 1, 1))
    with pytest.raises(BcoError, match="demos of 2-dim states cannot score explorations"):
        explore(EnvSpec("CartPole-v1"), ExploreSettings(strategy="auto"), demos=other)
