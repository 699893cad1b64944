"""BCO(alpha): interaction accounting, stopping rules, artifacts, and that the loop learns."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from pydantic import ValidationError

from bco import io
from bco.envs import EnvSpec
from bco.errors import BcoError
from bco.models import same_weights, transition_features
from bco.rollout import ContinuingRollout
from bco.stages.bco_alpha import (
    STOP_ITERATIONS,
    STOP_TARGET,
    run_bco_alpha,
)
from bco.stages.infer import changed_share
from bco.stages.inverse_model import fit_inverse_model
from bco.types import InferredActions

from . import claims
from .conftest import FAST_POLICY, FAST_TRAIN, LINEAR, bco_alpha_run


@pytest.fixture(scope="module")
def cartpole_bco0(cartpole_run):
    exploration = io.read_transitions(cartpole_run.exploration)
    idm, _ = fit_inverse_model(exploration, (0, 1, 2, 3), arch=LINEAR, config=FAST_TRAIN, seed=0)
    demos = io.read_demos(cartpole_run.demos)
    return exploration, idm, demos, io.read_reference(cartpole_run.expert_summary)


def test_every_post_demo_interaction_is_counted(cartpole_bco0):
    exploration, idm, demos, reference = cartpole_bco0
    settings = bco_alpha_run(alpha=0.01, max_iterations=3, patience=100, eval_episodes=2)
    result = run_bco_alpha(
        exploration, idm, demos, reference=reference, settings=settings,
        model_hash=io.model_sha256,
    )  # fmt: skip
    m = 10  # alpha * |I_pre| = 0.01 * 1000
    assert [r.iteration for r in result.rows] == [0, 1, 2, 3]
    assert [r.post_demo_interactions for r in result.rows] == [0, m, 2 * m, 3 * m]
    assert [r.idm_samples for r in result.rows] == [1000 + i * m for i in range(4)]
    assert result.pre_demo_interactions == 1000
    assert result.post_demo_interactions == 3 * m
    assert result.stop_reason == STOP_ITERATIONS
    evaluation = [r.evaluation_interactions for r in result.rows]
    assert evaluation[0] > 0 and all(b >= a for a, b in itertools.pairwise(evaluation))
    assert [a.bco_iteration for a in result.inferred] == [0, 1, 2, 3]


def test_the_shared_judge_uses_the_same_start_states_every_iteration(cartpole_bco0, monkeypatch):
    from bco.stages import bco_alpha as module

    exploration, idm, demos, reference = cartpole_bco0
    real, seen = module.evaluate, {}

    def recording(policy, settings, ref, workers=1):
        seen.setdefault(judge, []).append(settings.seed)
        return real(policy, settings, ref, workers=workers)

    monkeypatch.setattr(module, "evaluate", recording)
    for judge in ("shared", "fresh"):
        settings = bco_alpha_run(
            alpha=0.01, max_iterations=3, patience=100, eval_episodes=2, judge=judge
        )
        run_bco_alpha(
            exploration, idm, demos, reference=reference, settings=settings,
            model_hash=io.model_sha256,
        )  # fmt: skip
    assert 1 <= len(seen["shared"]) <= 4 and len(set(seen["shared"])) == 1
    assert len(set(seen["fresh"])) == 4 and seen["fresh"][0] == seen["shared"][0]
    with pytest.raises(ValidationError, match="'shared' or 'fresh'"):
        bco_alpha_run(judge="best")


def test_a_shared_judge_replays_no_policy_it_has_judged(cartpole_bco0, monkeypatch):
    """A policy whose weights equal the last judged one's would replay the same episodes: it
    keeps that score and spends no judging interaction; every other policy is judged."""
    from bco.stages import bco0
    from bco.stages import bco_alpha as module

    exploration, idm, demos, reference = cartpole_bco0
    cloned, judged = [], []
    real_clone, real_evaluate = bco0.clone, module.evaluate

    def clone(*args, **kwargs):
        cloned.append(real_clone(*args, **kwargs)[0])
        if len(cloned) == 3:  # iteration 2's policy: changed by hand, so it must be judged
            policy = cloned[-1]
            weight, bias = policy.layers[-1]
            policy.layers[-1] = (weight + 1e-3, bias)
        return cloned[-1], {}

    def evaluate(policy, *args, **kwargs):
        judged.append(policy)
        return real_evaluate(policy, *args, **kwargs)

    monkeypatch.setattr(bco0, "clone", clone)
    monkeypatch.setattr(module, "evaluate", evaluate)
    settings = bco_alpha_run(alpha=0.01, max_iterations=4, patience=100, eval_episodes=2)
    result = run_bco_alpha(
        exploration, idm, demos, reference=reference, settings=settings,
        model_hash=io.model_sha256,
    )  # fmt: skip
    rows = result.rows
    for i in range(1, len(rows)):
        same = same_weights(cloned[i - 1], cloned[i])
        spent = rows[i].evaluation_interactions - rows[i - 1].evaluation_interactions
        assert (spent == 0) == same, i
        if same:
            assert rows[i].normalized_score == rows[i - 1].normalized_score
    assert any(p is cloned[2] for p in judged)  # the changed policy was played
    assert len(judged) == 1 + sum(not same_weights(a, b) for a, b in itertools.pairwise(cloned))


def test_runs_of_different_seeds_interact_and_are_judged_on_different_episodes(
    cartpole_bco0, monkeypatch
):
    """Every random stream of BCO(alpha) derives from its seed: two seeds differ in their
    post-demonstration resets and judging episodes (so a sweep's seeds are independent), and
    seed 0 keeps the offsets the pipeline's run has always used."""
    from bco import seeds
    from bco.stages import bco_alpha as module

    exploration, idm, demos, reference = cartpole_bco0
    real_evaluate, judged, interacted = module.evaluate, {}, {}

    def judging(policy, settings, ref, workers=1):
        judged.setdefault(seed, []).append(settings.seed)
        return real_evaluate(policy, settings, ref, workers=workers)

    class Recording(ContinuingRollout):
        def run(self, model, steps, label, deterministic=False):
            out = super().run(model, steps, label, deterministic)
            interacted[seed] = (self.seed, out.obs)
            return out

    monkeypatch.setattr(module, "evaluate", judging)
    monkeypatch.setattr(module, "ContinuingRollout", Recording)
    for seed in (0, 1):
        settings = bco_alpha_run(alpha=0.01, max_iterations=1, eval_episodes=2, seed=seed)
        run_bco_alpha(
            exploration, idm, demos, reference=reference, settings=settings,
            model_hash=io.model_sha256,
        )  # fmt: skip
    assert interacted[0][0] == seeds.IMPROVE_ROLLOUT_SEED
    assert judged[0][0] == seeds.BCO_ALPHA_EVALUATION_SEED
    assert interacted[1][0] != interacted[0][0] and judged[1][0] != judged[0][0]
    assert not np.array_equal(interacted[0][1][0], interacted[1][1][0])  # other start states


def test_refits_draw_a_bounded_sample_per_epoch(cartpole_bco0):
    exploration, idm, demos, reference = cartpole_bco0
    settings = bco_alpha_run(alpha=0.01, max_iterations=1, eval_episodes=2, refit_samples=200)
    result = run_bco_alpha(
        exploration, idm, demos, reference=reference, settings=settings,
        model_hash=io.model_sha256,
    )  # fmt: skip
    assert result.final_inverse_model.info["training"]["epoch_samples"] == 200
    assert "epoch_samples" not in idm.info["training"]  # unset: not recorded, bytes as before
    assert result.final_inverse_model.info["metrics"]["train_samples"] == round(1010 * 0.7)


def test_refits_on_the_loops_kept_inputs_train_the_model_of_the_transitions(cartpole_bco0):
    """The loop keeps the inverse model's inputs and extends them by each iteration's
    transitions: a refit on kept inputs is the refit on the transitions, weights and metrics;
    inputs of another shape are refused."""
    exploration, idm, _, _ = cartpole_bco0
    idm_refit, _ = bco_alpha_run(alpha=0.01).refits()
    before = fit_inverse_model(
        exploration, (0, 1, 2, 3), arch=LINEAR, config=idm_refit, seed=5, init=idm
    )
    kept = transition_features(exploration.obs, exploration.next_obs, [0, 1, 2, 3])
    after = fit_inverse_model(
        exploration, (0, 1, 2, 3), arch=LINEAR, config=idm_refit, seed=5, init=idm,
        features=kept,
    )  # fmt: skip
    assert same_weights(before[0], after[0]) and before[1] == after[1]
    with pytest.raises(BcoError, match="inverse-model inputs of shape"):
        fit_inverse_model(
            exploration, (0, 1, 2, 3), arch=LINEAR, config=idm_refit, seed=5, features=kept[1:]
        )


def test_every_iteration_clones_with_the_pipelines_weighting(cartpole_bco0):
    """Iteration 0 is exactly `behavioral-clone` with the same weighting: BCO(alpha) starts
    from the pipeline's BCO(0), and a weighting changes the policy it clones."""
    from bco import seeds
    from bco.stages.clone import behavioral_clone, sample_weights
    from bco.stages.infer import infer_demo_actions

    exploration, idm, demos, reference = cartpole_bco0
    policies = {}
    for weighting in ("none", "confidence"):
        policy = FAST_POLICY.model_copy(update={"weighting": weighting})
        settings = bco_alpha_run(policy, alpha=0.01, max_iterations=1, eval_episodes=2)
        result = run_bco_alpha(
            exploration, idm, demos, reference=reference, settings=settings,
            model_hash=io.model_sha256,
        )  # fmt: skip
        policies[weighting] = io.model_sha256(result.bco0_policy)
    inferred = infer_demo_actions(demos, idm, model_sha256=io.model_sha256(idm), iteration=0)
    alone, _ = behavioral_clone(
        demos.env, inferred.obs, inferred.actions, arch=LINEAR, config=FAST_TRAIN,
        seed=seeds.refit_seed(0, 0), weights=sample_weights(inferred, "confidence", 0.1),
    )  # fmt: skip
    assert policies["confidence"] == io.model_sha256(alone)
    assert policies["confidence"] != policies["none"]


def test_a_given_bco0_policy_and_evaluation_give_the_run_it_would_compute(
    cartpole_bco0, monkeypatch
):
    """BCO(0)'s policy and final evaluation, given as the pipeline's stages wrote them, replace
    iteration 0's cloning and the summary's BCO(0) evaluation: the same rows and summary, the
    same policies to the bit, with one clone and one 20-episode evaluation fewer."""
    from dataclasses import replace

    from bco.settings import EvaluateSettings
    from bco.stages import bco0
    from bco.stages import bco_alpha as module
    from bco.stages.infer import infer_demo_actions

    exploration, idm, demos, reference = cartpole_bco0
    settings = replace(
        bco_alpha_run(alpha=0.01, max_iterations=3, patience=100, eval_episodes=2),
        final=EvaluateSettings(episodes=20),
    )
    calls = {"clone": 0, "evaluate": 0}
    real_clone, real_evaluate = bco0.clone, module.evaluate

    def clone(*args, **kwargs):
        calls["clone"] += 1
        return real_clone(*args, **kwargs)

    def counted_evaluate(policy, settings, *args, **kwargs):
        calls["evaluate"] += settings.episodes
        return real_evaluate(policy, settings, *args, **kwargs)

    monkeypatch.setattr(bco0, "clone", clone)
    monkeypatch.setattr(module, "evaluate", counted_evaluate)

    def run(**given):
        calls.update(clone=0, evaluate=0)
        policy = given.pop("policy", None)
        result = run_bco_alpha(
            exploration, idm, demos, reference=reference, settings=settings,
            model_hash=io.model_sha256, bco0_policy=policy,
        )  # fmt: skip
        summary = module.summarize(result, demos, settings=settings, reference=reference, **given)
        return result, summary, dict(calls)

    computed, computed_summary, computed_calls = run()
    inferred = infer_demo_actions(demos, idm, model_sha256="", iteration=0)
    policy, _ = real_clone(inferred, settings.policy, seed=settings.loop.seed)
    evaluation = real_evaluate(policy, settings.final, reference)[1]
    given, given_summary, given_calls = run(policy=policy, bco0_evaluation=evaluation)

    assert given.rows == computed.rows
    assert given_summary == computed_summary
    for a, b in [
        (given.best_policy, computed.best_policy),
        (given.final_policy, computed.final_policy),
    ]:
        assert io.model_bytes(a) == io.model_bytes(b)
    assert given.bco0_policy is policy
    assert given_calls["clone"] == computed_calls["clone"] - 1
    # One final evaluation fewer: BCO(0)'s, which is the best policy's too where BCO(0) stayed
    # the best.
    assert given_calls["evaluate"] == computed_calls["evaluate"] - settings.final.episodes


def test_a_given_bco0_policy_or_evaluation_of_another_kind_is_refused(cartpole_bco0):
    """A BCO(0) policy the refits cannot continue, or an evaluation by another protocol or
    reference than the final one's, is refused with what differs."""
    from dataclasses import replace

    from bco.errors import BcoError
    from bco.models import Architecture
    from bco.settings import EvaluateSettings, PolicySettings
    from bco.stages.bco0 import check_given_evaluation, check_given_policy
    from bco.stages.clone import behavioral_clone
    from bco.stages.evaluate import evaluate
    from bco.types import ExpertReference

    from .conftest import FAST_TRAIN

    _, _, demos, reference = cartpole_bco0
    arch = Architecture(hidden=(8,), activation="leaky_relu")
    policy, _ = behavioral_clone(
        demos.env, demos.obs, np.zeros(len(demos.obs), np.int64), arch=arch, config=FAST_TRAIN,
        seed=0,
    )  # fmt: skip
    check_given_policy(policy, PolicySettings(hidden="8"), demos.env)
    with pytest.raises(BcoError, match="settings ask for"):
        check_given_policy(policy, PolicySettings(hidden="linear"), demos.env)
    final = EvaluateSettings(episodes=3)
    evaluation = evaluate(policy, final, reference)[1]
    check_given_evaluation(evaluation, demos.env, final, reference)
    for other, says in [
        (EvaluateSettings(episodes=4), "ran 3 deterministic episodes"),
        (EvaluateSettings(episodes=3, seed=7), "final evaluation runs 3 deterministic"),
    ]:
        with pytest.raises(BcoError, match=says):
            check_given_evaluation(evaluation, demos.env, other, reference)
    stochastic = replace(evaluation, deterministic=False)
    with pytest.raises(BcoError, match="stochastic"):
        check_given_evaluation(stochastic, demos.env, final, reference)
    elsewhere = ExpertReference(reference.expert_return + 1, reference.random_return)
    with pytest.raises(BcoError, match="other returns"):
        check_given_evaluation(evaluation, demos.env, final, elsewhere)


def test_target_reached_by_bco0_needs_no_interaction(cartpole_bco0):
    exploration, idm, demos, reference = cartpole_bco0
    settings = bco_alpha_run(alpha=0.01, target_score=0.9, eval_episodes=3)
    result = run_bco_alpha(
        exploration, idm, demos, reference=reference, settings=settings,
        model_hash=io.model_sha256,
    )  # fmt: skip
    assert result.stop_reason == STOP_TARGET
    assert result.post_demo_interactions == 0 and len(result.rows) == 1


def test_interaction_continues_across_calls(cartpole_run):
    """Small budgets must not restart the episode each time: 3 x 40 steps == 120 steps.

    The expert keeps CartPole up for its whole 500 steps, so no episode ends inside these calls
    and each call must start where the previous one stopped."""
    expert = io.read_model(cartpole_run.expert_summary.parent / "policy.safetensors")
    one = ContinuingRollout(expert.env, seed=7).run(expert, 120, "x", deterministic=True)
    parts = ContinuingRollout(expert.env, seed=7)
    pieces = [parts.run(expert, 40, "x", deterministic=True) for _ in range(3)]
    assert not (one.terminated.any() or one.truncated.any())
    np.testing.assert_array_equal(one.obs, np.concatenate([p.obs for p in pieces]))
    assert [int(p.frame_index[0]) for p in pieces] == [0, 40, 80]
    assert {int(e) for p in pieces for e in p.episode_index} == {0}


def test_interaction_resets_only_when_an_episode_ends(cartpole_run):
    """Past the 500-step limit the next episode starts from reset(seed + 1), frame 0."""
    expert = io.read_model(cartpole_run.expert_summary.parent / "policy.safetensors")
    rollout = ContinuingRollout(expert.env, seed=7)
    first = rollout.run(expert, 450, "x", deterministic=True)
    second = rollout.run(expert, 100, "x", deterministic=True)
    assert not first.truncated.any() and second.truncated[49] and second.truncated.sum() == 1
    assert second.frame_index[49] == 499 and second.frame_index[50] == 0
    assert list(second.episode_index[[49, 50]]) == [0, 1]
    env = expert.env.spec.make()
    start, _ = env.reset(seed=8)
    np.testing.assert_array_equal(second.obs[50], start.astype(np.float32))


def test_bco_alpha_improves_mountaincar_inference():
    """Post-demo interaction of the imitation policy visits the expert's states, where random
    exploration never went: from a deliberately short exploration, the inferred actions get
    closer to the withheld true ones (claims.bco_alpha_inference_gain). 10 seeds, AVX2 and
    default kernels (scripts/test_margins.py): accuracy after four iterations 0.935 to 0.994
    (s.d. 0.02; the bound is 4 s.d. below the worst), the gain over iteration 0 0.05 to
    0.38, positive in all 20 runs. (From the paper's 2000-step exploration the gain after 12
    iterations was 0.002 to 0.11 over 10 seeds: too close to 0 for one run to show it.)"""
    result = claims.bco_alpha_inference_gain(0)
    assert result["last"] >= 0.85, result
    assert result["last"] > result["first"], result


def test_cli_writes_the_run_folder(cli, cartpole_run, tmp_path):
    exploration = io.read_transitions(cartpole_run.exploration)
    idm, _ = fit_inverse_model(exploration, (0, 1, 2, 3), arch=LINEAR, config=FAST_TRAIN, seed=0)
    io.write_model(tmp_path / "idm.safetensors", idm)
    out, metrics = tmp_path / "run", tmp_path / "metrics.json"
    args = [
        "bco-alpha", "--alpha", "0.01", "--exploration", str(cartpole_run.exploration),
        "--inverse-model", str(tmp_path / "idm.safetensors"), "--demos", str(cartpole_run.demos),
        "--expert-summary", str(cartpole_run.expert_summary), "--max-iterations", "2",
        "--eval-episodes", "2", "--final-episodes", "3", "--max-epochs", "30",
        "--workers", "1", "--out", str(out), "--metrics-out", str(metrics),
    ]  # fmt: skip
    r = cli(*args)
    assert r.code == 0, r.err
    m = json.loads(metrics.read_text())
    assert m["iterations"] == len(io.read_iterations(out / "iterations.parquet")) - 1
    assert m["pre_demo_interactions"] == 1000 and m["episodes"] == 3
    assert m["post_demo_interactions"] == 10 * m["iterations"]
    judged = io.read_iterations(out / "iterations.parquet")[-1].evaluation_interactions
    assert m["evaluation_interactions"] == judged > 0
    assert m["total_interactions"] == 1000 + m["post_demo_interactions"] + judged
    assert m["judge"] == "shared" and m["weighting"] == "none"
    assert sorted(p.name for p in (out / "inferred").iterdir())[0] == "iteration-000.parquet"
    for name in ("policy_best", "policy_final", "inverse_model_final"):
        io.read_model(out / f"{name}.safetensors")

    r = cli(*args[:-4], "--demo-episodes", "9", "--out", str(tmp_path / "x"))
    assert r.code == 2 and "asked for 9 demo trajectories, the file has 3" in r.err
    assert "Traceback" not in r.err and not (tmp_path / "x").exists()


def test_report_lays_out_table1_beside_the_paper(cli, tmp_path):
    folder = tmp_path / "mountaincar" / "metrics" / "bco_alpha"
    folder.mkdir(parents=True)
    for alpha, post in ((0.002, 120), (0.01, 800)):
        run = {
            "env_id": "MountainCar-v0", "alpha": alpha, "demo_episodes": 4,
            "pre_demo_interactions": 2000, "post_demo_interactions": post,
            "post_demo_interactions_to_best": post // 2, "normalized_score": 0.97,
            "bco0_normalized_score": 0.8, "episodes": 100, "evaluation_interactions": 5000,
        }  # fmt: skip
        (folder / f"a{alpha}-d4.json").write_text(json.dumps(run))
    (folder / "a0.01-d4.iterations.json").write_text("[]")  # plot data, not a run
    r = cli("report", "--data", str(tmp_path), "--out-dir", str(tmp_path / "rep"))
    assert r.code == 0, r.err
    row = next(line for line in r.out.splitlines() if line.startswith("| 4 "))
    assert "0.800" in row and "120 (60 to best; paper 8,387)" in row
    assert "800 (400 to best; paper 31,200)" in row
    # total = pre-demo 2000 + post-demo + 5000 judging (computed for files without the field)
    assert "120 (60 to best; paper 8,387); total 7,120" in row
    assert "10,000 judging interactions over these 2 runs" in r.out
    assert (tmp_path / "rep" / "results.md").read_text().strip() in r.out


def _audit(env, actions) -> InferredActions:
    n = len(actions)
    return InferredActions(
        env=env, episode_index=np.zeros(n, np.int64), frame_index=np.arange(n),
        obs=np.zeros((n, env.obs_dim), np.float32), next_obs=np.zeros((n, env.obs_dim), np.float32),
        actions=np.asarray(actions), probs=None, std=None, confidence=np.ones(n, np.float32),
        bco_iteration=0, model_sha256="",
    )  # fmt: skip


def test_changed_share_of_discrete_actions():
    env = EnvSpec("CartPole-v1").describe()
    before = _audit(env, [0, 1, 1, 0])
    assert changed_share(before, _audit(env, [0, 1, 1, 0])) == 0.0
    assert changed_share(before, _audit(env, [1, 1, 0, 0])) == 0.5
    assert changed_share(before, _audit(env, [1, 0, 0, 1])) == 1.0


def test_changed_share_of_continuous_actions_uses_the_confidence_band():
    env = EnvSpec("Reacher-v5").describe()  # two torques in [-1, 1]: the band is 0.1
    before = _audit(env, np.zeros((4, 2), np.float32))
    after = _audit(env, np.array([[0.09, -0.09], [0.11, 0.0], [0.0, -0.2], [0.0, 0.0]]))
    assert changed_share(before, after) == 0.5  # rows 1 and 2 moved past the band, in any dim
