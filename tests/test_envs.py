"""Environment descriptions and the command-line parsers of feature indices and env kwargs."""

from __future__ import annotations

import pytest

from bco.envs import EnvSpec, parse_env_kwargs, parse_indices
from bco.errors import BcoError
from bco.layout import domain_slug


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (None, (0, 1, 2, 3, 4, 5)),
        ("all", (0, 1, 2, 3, 4, 5)),
        (" ALL ", (0, 1, 2, 3, 4, 5)),
        ("", (0, 1, 2, 3, 4, 5)),
        ("3", (3,)),
        ("0-3", (0, 1, 2, 3)),
        ("4,0-1", (4, 0, 1)),  # order kept: it is the model's input order
        (" 0 - 1 , 5 ", (0, 1, 5)),
        ("2-2", (2,)),
        ("0-5", (0, 1, 2, 3, 4, 5)),
    ],
)
def test_feature_indices(text, expected):
    assert parse_indices(text, obs_dim=6) == expected


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("6", r"indices \[6\] out of range for a 6-dim observation"),
        ("4-7", r"indices \[6, 7\] out of range"),
        ("-1", "use a list such as 0,1,6-7"),
        ("0,1,0", "repeat an index"),
        ("0-2,1", "repeat an index"),
        ("3-1", "the range 3-1 ends before it starts"),
        ("a,b", "use a list such as"),
        ("1,,2", "use a list such as"),
        ("1-2-3", "use a list such as"),
    ],
)
def test_bad_feature_indices_are_refused(text, message):
    with pytest.raises(BcoError, match=message):
        parse_indices(text, obs_dim=6)


def test_env_kwargs():
    assert parse_env_kwargs("") == {}
    assert parse_env_kwargs('{"max_episode_steps": 50}') == {"max_episode_steps": 50}
    with pytest.raises(BcoError, match="JSON object"):
        parse_env_kwargs("[1, 2]")
    with pytest.raises(BcoError, match="JSON object"):
        parse_env_kwargs("{max")


def test_env_description_and_slug():
    info = EnvSpec("MountainCar-v0").describe()
    assert (info.obs_dim, info.action_space.n, info.max_episode_steps) == (2, 3, 200)
    assert info.spec.describe() == info
    assert [domain_slug(e) for e in ("CartPole-v1", "Reacher-v5", "ALE/Pong-v5")] == [
        "cartpole", "reacher", "pong",
    ]  # fmt: skip
