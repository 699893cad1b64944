"""Exports for Minari (loaded back with Minari) and `imitation` (its documented layout)."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq

from bco import io


def test_imitation_layout_one_row_per_trajectory(cli, cartpole_run, tmp_path):
    out = tmp_path / "traj.parquet"
    r = cli("export", str(cartpole_run.exploration), "--to", "imitation", "--out", str(out))
    assert r.code == 0, r.err
    table = pq.read_table(out)
    # imitation.data.huggingface_utils.trajectories_to_dict: obs, acts, infos, terminal, rews
    assert table.column_names == ["obs", "acts", "infos", "terminal", "rews"]
    t = io.read_transitions(cartpole_run.exploration)
    episodes = list(dict.fromkeys(t.episode_index.tolist()))
    assert table.num_rows == len(episodes)
    rows = table.to_pylist()
    for row, e in zip(rows, episodes, strict=True):
        mine = t.episode_index == e
        assert len(row["obs"]) == len(row["acts"]) + 1 == mine.sum() + 1
        np.testing.assert_allclose(row["obs"][:-1], t.obs[mine])
        assert row["acts"] == t.actions[mine].tolist()
        assert [json.loads(i) for i in row["infos"]] == [{}] * int(mine.sum())
        assert row["terminal"] == bool(t.terminated[mine][-1])
    assert np.isclose(sum(sum(row["rews"]) for row in rows), t.rewards.sum())


def test_minari_dataset_loads_with_minari(cli, cartpole_run, tmp_path, monkeypatch):
    import minari

    root = tmp_path / "datasets"
    r = cli("export", str(cartpole_run.exploration), "--to", "minari", "--out", str(root),
            "--dataset-id", "bco/cartpole-test-v0")  # fmt: skip
    assert r.code == 0, r.err
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    dataset = minari.load_dataset("bco/cartpole-test-v0")
    t = io.read_transitions(cartpole_run.exploration)
    assert dataset.total_steps == len(t)
    first = next(dataset.iterate_episodes())
    mine = t.episode_index == t.episode_index[0]
    np.testing.assert_allclose(first.observations[:-1], t.obs[mine])
    np.testing.assert_array_equal(first.actions, t.actions[mine])
    assert bool(first.terminations[-1]) == bool(t.terminated[mine][-1])

    again = cli("export", str(cartpole_run.exploration), "--to", "minari", "--out", str(root),
                "--dataset-id", "bco/cartpole-test-v0")  # fmt: skip
    assert again.code == 2 and "already exists" in again.err


def test_state_only_demos_cannot_be_exported_as_trajectories(cli, cartpole_run, tmp_path):
    r = cli("export", str(cartpole_run.demos), "--to", "imitation", "--out", str(tmp_path / "x"))
    assert r.code == 2 and "has no actions" in r.err and not (tmp_path / "x").exists()
