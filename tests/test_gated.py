"""Robot-gated DAgger: the expert is asked only where the gate fires; labels are accounted.

What a user relies on: the gated trainers ask the expert for nothing but the labels they keep
(a costly or human expert is charged exactly for those), every imitation trainer reports the
same account (labels, interventions, their length, the gate's precision), a label budget is
never exceeded and survives a save, and the gated trainers save and load pickle-free.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

from dagger_gym.experts import CostedExpert, expert_for
from dagger_gym.trainers import (
    ALGOS,
    DAgger,
    EnsembleDAgger,
    HGDAgger,
    LazyDAgger,
    SafeDAgger,
    ThriftyDAgger,
)
from dagger_gym.trainers.collectors.labels import ExpertLabeller
from dagger_gym.trainers.gated.models import risk_targets
from dagger_gym.trainers.imitation.accounting import LabelBudget, QueryAccount
from dagger_gym.wrappers import QueryExpert

torch.set_num_threads(1)

ENV = "CartPole-v1"
FAST = {"steps_per_round": 300, "n_eval_episodes": 2, "learner_kwargs": {"gradient_steps": 60}}
ON_DEMAND = [SafeDAgger, LazyDAgger, ThriftyDAgger]


def costed(per_switch: float = 0.0) -> CostedExpert:
    return CostedExpert(expert_for(ENV), per_label=1.0, per_switch=per_switch)


@pytest.mark.parametrize("trainer", ON_DEMAND, ids=lambda t: t.__name__)
def test_on_demand_trainers_ask_the_expert_only_for_the_labels_they_keep(trainer: type) -> None:
    expert = costed(per_switch=5.0)
    model = trainer("MlpPolicy", ENV, expert=expert, seed=0, **FAST).learn(1500)
    account = model.query_account
    assert expert.labels_given == account.labels_total == len(model.dataset)
    assert expert.labels_charged == account.labels_total
    assert expert.switches_charged == account.interventions_total
    assert expert.cost == pytest.approx(account.labels_total + 5.0 * account.interventions_total)
    # Round 1 is the expert's demonstration; after it the expert labels fewer states than visited.
    later = model.round_history[1:]
    assert later, "the run had a gated round"
    assert sum(r["labels_asked"] for r in later) < 300 * len(later)
    for row in later:
        assert 0 <= row["intervention_length"] <= row["labels_asked"]


def test_dagger_and_ensemble_dagger_label_every_step_and_count_one_run_per_episode() -> None:
    for trainer in (DAgger, EnsembleDAgger):
        model = trainer("MlpPolicy", ENV, seed=0, **FAST).learn(900)
        account = model.query_account
        assert account.labels_total == len(model.dataset) == 900
        episodes = model.dataset.episodes
        # Every visited state is labelled, so each episode's labels are one run.
        runs = len(np.unique(episodes)) + sum(
            1 for r in model.round_history[1:] if r["interventions"] > 0
        )
        assert account.interventions_total <= runs
        assert account.interventions_total >= len(np.unique(episodes))


def test_the_account_from_rows_equals_the_live_one() -> None:
    model = HGDAgger("MlpPolicy", ENV, seed=0, gate=0.5, **FAST).learn(1200)
    recount = QueryAccount(1)
    recount.add_rows(model.dataset.episodes, model.dataset.steps)
    assert recount.labels_total == model.query_account.labels_total
    assert recount.interventions_total == model.query_account.interventions_total


def test_a_label_budget_is_never_exceeded_and_ends_the_run() -> None:
    model = DAgger("MlpPolicy", ENV, seed=0, label_budget=700, **FAST).learn(5000)
    assert len(model.dataset) == 700
    assert model.query_account.labels_total == 700
    assert model.num_timesteps < 1000  # learn stopped with the budget, not at 5,000 steps
    assert len(model.round_history) == 3  # 300 + 300 + 100, the last round kept and evaluated


def test_a_label_budget_per_round_ends_each_round() -> None:
    model = DAgger("MlpPolicy", ENV, seed=0, label_budget="labels:120/round", **FAST).learn(900)
    asked = [int(r["labels_asked"]) for r in model.round_history]
    assert asked[:-1] == [120] * (len(asked) - 1)  # each round ends at its 120th label
    assert asked[-1] == 900 - 120 * (len(asked) - 1)  # the last one at learn's 900 steps


@pytest.mark.parametrize("trainer", [HGDAgger, LazyDAgger], ids=lambda t: t.__name__)
def test_an_interventions_budget_per_round_holds(trainer: type) -> None:
    budget = "interventions:3/round"
    extra = {"classifier_steps": 100} if trainer is LazyDAgger else {}
    model = trainer("MlpPolicy", ENV, seed=0, label_budget=budget, **FAST, **extra).learn(1200)
    assert model.round_history
    for row in model.round_history:
        assert row["interventions"] <= 3


def test_thrifty_opens_at_most_its_interventions_per_round() -> None:
    model = ThriftyDAgger("MlpPolicy", ENV, seed=0, interventions_per_round=4, **FAST).learn(1500)
    gated = model.round_history[1:]
    assert gated
    for row in gated:
        assert row["interventions"] <= 4
        assert row["gate_novelty"] + row.get("gate_risk", 0.0) >= row["interventions"]


def test_a_spent_budget_stays_spent_after_save_and_load(tmp_path: object) -> None:
    path = f"{tmp_path}/model.zip"
    model = DAgger("MlpPolicy", ENV, seed=0, label_budget=600, **FAST).learn(600)
    model.save(path)
    loaded = DAgger.load(path, env=ENV)
    assert loaded.query_account.labels_total == 600
    before = loaded.num_timesteps
    loaded.learn(600, reset_num_timesteps=False)
    assert loaded.num_timesteps == before  # nothing more was asked


@pytest.mark.parametrize(
    "value",
    ["labels", "labels:0", "tokens:5", {"labels": 5, "per": "episode"}, {"label": 5}, 0, 2.5],
)
def test_a_bad_label_budget_is_refused_with_the_forms_accepted(value: object) -> None:
    with pytest.raises(ValueError, match="label_budget"):
        DAgger("MlpPolicy", ENV, label_budget=value, **FAST)


def test_label_budget_forms() -> None:
    assert LabelBudget.parse(500) == LabelBudget(labels=500)
    assert LabelBudget.parse("interventions: 20 / round") == LabelBudget(
        interventions=20, per="round"
    )
    assert LabelBudget.parse({"labels": 5, "interventions": 2}) == LabelBudget(5, 2, "run")
    assert LabelBudget.parse(None) is None


def test_an_interventions_budget_is_refused_on_ray() -> None:
    with pytest.raises(ValueError, match="local collector"):
        DAgger("MlpPolicy", ENV, collector="ray", label_budget="interventions:3", **FAST)


@pytest.mark.parametrize(
    "trainer", [SafeDAgger, EnsembleDAgger, LazyDAgger, ThriftyDAgger], ids=lambda t: t.__name__
)
def test_gated_trainers_save_and_load_pickle_free(trainer: type, tmp_path: object) -> None:
    model = trainer("MlpPolicy", ENV, seed=1, **FAST).learn(600)
    path = f"{tmp_path}/model.zip"
    model.save(path)
    loaded = trainer.load(path, env=ENV)  # the safe (pickle-free) load is the default
    obs = np.stack([gym.make(ENV).reset(seed=k)[0] for k in range(8)])
    expected = model.predict(obs, deterministic=True)[0]
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], expected)
    assert type(loaded.policy) is type(model.policy)


def test_the_gated_trainers_are_named_for_the_command_line() -> None:
    names = {"safe-dagger", "ensemble-dagger", "lazy-dagger", "thrifty-dagger"}
    assert names <= set(ALGOS)


def test_bad_gate_arguments_name_the_fix() -> None:
    with pytest.raises(ValueError, match="hand_back"):
        LazyDAgger("MlpPolicy", ENV, hand_back=-1.0, **FAST)
    with pytest.raises(ValueError, match="n_members"):
        ThriftyDAgger("MlpPolicy", ENV, n_members=1, **FAST)
    with pytest.raises(ValueError, match="interventions_per_round"):
        ThriftyDAgger("MlpPolicy", ENV, interventions_per_round=0, **FAST)
    with pytest.raises(ValueError, match="first_round"):
        SafeDAgger("MlpPolicy", ENV, first_round="human", **FAST)


def test_risk_targets_discount_the_next_failure() -> None:
    targets = risk_targets(np.array([False, False, True, False, False]), gamma=0.5)
    np.testing.assert_allclose(targets, [0.25, 0.5, 1.0, 0.0, 0.0])


def test_query_expert_on_demand_labels_only_when_asked() -> None:
    expert = costed()
    env = QueryExpert(gym.make(ENV), expert, on_demand=True)
    with pytest.raises(RuntimeError, match="reset"):
        env.query_expert()
    observation, info = env.reset(seed=0)
    assert "expert_action" not in info
    for _ in range(5):
        _, _, _, _, info = env.step(0)
        assert "expert_action" not in info
    assert expert.labels_given == 0
    label = env.query_expert()["expert_action"]
    assert expert.labels_given == 1
    assert label == expert_for(ENV).label(env.unwrapped.state.astype(np.float32), None)
    del observation


def test_an_on_demand_trainer_refuses_envs_that_label_every_step() -> None:
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env(ENV, n_envs=1, wrapper_class=QueryExpert, wrapper_kwargs={"expert": "env"})
    with pytest.raises(ValueError, match="on_demand=True"):
        ExpertLabeller(venv, expert_for(ENV), on_demand=True)


def test_runs_plot_against_labels_and_interventions(
    tmp_path: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dagger_gym.cli import main
    from dagger_gym.plotting import read_progress

    monkeypatch.chdir(str(tmp_path))
    hyperparams = ["steps_per_round=300", "n_eval_episodes=2"]
    argv = ["train", "--algo", "thrifty-dagger", "--env", ENV, "--n-timesteps", "900"]
    argv += ["--hyperparams", *hyperparams]
    assert main([*argv, "learner_kwargs={'gradient_steps': 50}", "--verbose", "0"]) == 0
    run = f"{tmp_path}/logs/thrifty-dagger/CartPole-v1_1"
    labels, _ = read_progress(run, "eval/mean_reward", x="labels")
    switches, _ = read_progress(run, "eval/mean_reward", x="interventions")
    assert labels[0] == 300 and labels == sorted(labels) and len(switches) == len(labels)
    assert switches[0] >= 1 and switches == sorted(switches)
    out = f"{tmp_path}/curve.png"
    assert main(["plot", run, "--x", "interventions", "--output", out]) == 0
    assert main(["plot", run, "--x", "no/such_column", "--output", out]) == 2
