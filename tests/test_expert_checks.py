"""Every expert label is checked; expert errors in VecEnv workers surface; the shipped experts."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from dagger_gym.experts import (
    CallableExpert,
    Expert,
    ExpertError,
    expert_for,
    register_expert,
    shipped_experts,
)
from dagger_gym.trainers.collectors.labels import ExpertLabeller
from dagger_gym.wrappers import EXPERT_ACTION_KEY, EXPERT_ERROR_KEY, QueryExpert

BOX = gym.spaces.Box(-2.0, 2.0, (1,), np.float32)


def turns_bad(good, bad, after: int = 3):
    """A batch function returning ``good(n)`` for ``after`` calls, then ``bad(n)``."""
    calls = {"n": 0}

    def labels(obs):
        calls["n"] += 1
        return (good if calls["n"] <= after else bad)(len(obs))

    return labels


BAD_LABELS = {
    "discrete nan": (gym.spaces.Discrete(2), lambda n: np.full(n, np.nan), "not a finite integer"),
    "discrete too big": (gym.spaces.Discrete(2), lambda n: np.full(n, 2), r"outside .*0\.\.1"),
    "discrete below start": (
        gym.spaces.Discrete(3, start=1),
        lambda n: np.zeros(n, dtype=int),
        r"outside .*1\.\.3",
    ),
    "discrete fraction": (
        gym.spaces.Discrete(2),
        lambda n: np.full(n, 0.5),
        "not a finite integer",
    ),
    "discrete two columns": (gym.spaces.Discrete(2), lambda n: np.zeros((n, 2), int), "shape"),
    "discrete strings": (gym.spaces.Discrete(2), lambda n: np.array(["1"] * n), "not a number"),
    "box nan": (BOX, lambda n: np.full((n, 1), np.nan), "not finite"),
    "box inf": (BOX, lambda n: np.full((n, 1), -np.inf), "not finite"),
    "unbounded box inf": (
        gym.spaces.Box(-np.inf, np.inf, (2,)),
        lambda n: np.tile([0.0, np.inf], (n, 1)),
        "not finite",
    ),
    "box wrong width": (BOX, lambda n: np.zeros((n, 2)), r"where \(\d+, 1\) is due"),
    "box too few rows": (BOX, lambda n: np.zeros((n - 1, 1)), r"where \(\d+, 1\) is due"),
    "multidiscrete": (
        gym.spaces.MultiDiscrete([2, 3]),
        lambda n: np.tile([1, 3], (n, 1)),
        "outside",
    ),
    "multibinary": (gym.spaces.MultiBinary(2), lambda n: np.tile([0, 2], (n, 1)), "0 and 1"),
}


@pytest.mark.parametrize("case", sorted(BAD_LABELS))
@pytest.mark.parametrize("batch", [3, 40])
def test_a_bad_label_after_good_ones_is_refused_naming_expert_and_value(case, batch):
    space, bad, reason = BAD_LABELS[case]
    good = lambda n: np.stack([space.sample() for _ in range(n)])  # noqa: E731
    expert = CallableExpert(turns_bad(good, bad), space)
    observations = np.zeros((batch, 4))
    for _ in range(3):
        assert len(expert.label_batch(observations)) == batch
    with pytest.raises(ExpertError, match=reason) as error:
        expert.label_batch(observations)
    message = str(error.value)
    assert "CallableExpert(function=turns_bad.<locals>.labels" in message
    assert "returned" in message and str(space) in message


def test_the_message_shows_the_bad_value_and_its_row():
    expert = CallableExpert(lambda obs: np.array([0, 1, 7, 1]), gym.spaces.Discrete(2))
    with pytest.raises(ExpertError, match=r"returned 7 \(dtype int64\) for observation 2 of"):
        expert.label_batch(np.zeros((4, 4)))


def test_labels_in_other_forms_of_the_space_are_cast():
    discrete = gym.spaces.Discrete(3, start=1)
    column = CallableExpert(lambda obs: np.full((len(obs), 1), 3.0), discrete)
    assert column.label_batch(np.zeros((5, 2))).tolist() == [3] * 5
    assert column.label_batch(np.zeros((5, 2))).dtype == np.int64
    flags = CallableExpert(lambda obs: obs[:, 0] > 0, gym.spaces.Discrete(2))
    assert flags.label_batch(np.array([[1.0], [-1.0]])).tolist() == [1, 0]
    flat = CallableExpert(lambda obs: obs[:, 0], BOX)
    labels = flat.label_batch(np.array([[0.5], [-1.5]]))
    assert labels.shape == (2, 1) and labels.dtype == np.float32
    assert CallableExpert(lambda obs: 1.0, BOX).label(np.zeros(1)).shape == (1,)


def test_box_labels_outside_the_bounds_are_clipped_with_one_warning():
    expert = CallableExpert(lambda obs: obs * 10.0, BOX)
    observations = np.array([[0.1], [-1.0], [1.0]])
    with pytest.warns(UserWarning, match=r"clipped into the bounds") as record:
        labels = expert.label_batch(observations)
    assert len(record) == 1 and "CallableExpert" in str(record[0].message)
    np.testing.assert_allclose(labels[:, 0], [1.0, -2.0, 2.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_allclose(expert.label_batch(observations * 3)[:, 0], [2.0, -2.0, 2.0])


def test_query_expert_names_the_env_and_the_step_of_a_bad_label():
    expert = CallableExpert(
        turns_bad(lambda n: np.zeros(n, int), lambda n: np.full(n, 9), after=4),
        gym.spaces.Discrete(2),
    )
    env = QueryExpert(gym.make("CartPole-v1"), expert)
    env.reset(seed=0)
    for _ in range(3):
        env.step(0)
    with pytest.raises(ExpertError) as error:
        env.step(0)
    message = str(error.value)
    assert "CartPole-v1 at step 4 of the episode (expert query 5 of this env)" in message
    assert "returned 9" in message and "CallableExpert" in message


def test_the_labeller_names_the_env_index_of_a_bad_label():
    def labels(obs):  # env 1 of the batch turns bad at the third VecEnv step
        labels.calls += 1
        out = np.zeros(len(obs), dtype=int)
        out[1] = 5 if labels.calls == 3 else 0
        return out

    labels.calls = 0
    venv = make_vec_env("CartPole-v1", n_envs=3)
    labeller = ExpertLabeller(venv, CallableExpert(labels, gym.spaces.Discrete(2)))
    assert not labeller.in_env
    labeller.after_reset(venv.reset())
    obs, _, dones, infos = venv.step(np.zeros(3, dtype=int))
    labeller.after_step(obs, infos, dones)
    obs, _, dones, infos = venv.step(np.zeros(3, dtype=int))
    with pytest.raises(ExpertError, match=r"returned 5 .*for env 1 of the VecEnv at VecEnv step 2"):
        labeller.after_step(obs, infos, dones)
    venv.close()


def test_the_labeller_checks_labels_coming_from_the_envs():
    """An expert overriding ``label`` skips its own check; the labeller still checks."""

    class Unchecked(Expert):
        def label(self, observation, env=None):
            return np.float64("nan")

    venv = DummyVecEnv(
        [lambda: QueryExpert(gym.make("CartPole-v1"), Unchecked(gym.spaces.Discrete(2)))]
    )
    labeller = ExpertLabeller(venv, Unchecked(gym.spaces.Discrete(2)))
    venv.reset()
    with pytest.raises(ExpertError, match=r"for env 0 of the VecEnv at VecEnv step 0"):
        labeller.after_reset(None)
    venv.close()


class RaisesAtCall(Expert):
    """Labels CartPole like the shipped expert, and raises at its ``fail_at``-th call."""

    def __init__(self, fail_at: int = 5) -> None:
        super().__init__(gym.spaces.Discrete(2))
        self.fail_at = fail_at
        self.calls = 0

    def _label_batch(self, observations):
        self.calls += 1
        if self.calls == self.fail_at:
            raise RuntimeError(f"boom at call {self.calls}")
        return (observations[:, 2] > 0).astype(np.int64)


def _label_until_error(venv, expert):
    labeller = ExpertLabeller(venv, expert)
    assert labeller.in_env
    labeller.after_reset(venv.reset())
    for _ in range(10):
        obs, _, dones, infos = venv.step(np.zeros(venv.num_envs, dtype=int))
        assert obs.shape == (venv.num_envs, 4)  # the env's step stays valid
        labeller.after_step(obs, infos, dones)
    raise AssertionError("the expert's error was not raised")


@pytest.mark.parametrize("vec_env_cls", [DummyVecEnv, SubprocVecEnv])
def test_an_expert_raising_in_a_worker_surfaces_with_its_own_traceback(vec_env_cls):
    expert = RaisesAtCall()
    kwargs = {"start_method": "fork"} if vec_env_cls is SubprocVecEnv else {}
    venv = make_vec_env(
        "CartPole-v1",
        n_envs=2,
        vec_env_cls=vec_env_cls,
        vec_env_kwargs=kwargs,
        wrapper_class=QueryExpert,
        wrapper_kwargs={"expert": expert, "defer_errors": True},
    )
    try:
        with pytest.raises(ExpertError) as error:
            _label_until_error(venv, expert)
    finally:
        venv.close()
    message = str(error.value)
    assert "RaisesAtCall(action_space=Discrete(2)) raised RuntimeError" in message
    assert "RuntimeError: boom at call 5" in message
    assert "Traceback (most recent call last)" in message and "in _label_batch" in message
    assert "of the VecEnv at VecEnv step" in message and "CartPole-v1 at step" in message


def test_a_deferred_error_leaves_the_observation_and_no_label():
    env = QueryExpert(gym.make("CartPole-v1"), RaisesAtCall(fail_at=1), defer_errors=True)
    observation, info = env.reset(seed=0)
    assert observation.shape == (4,)
    assert EXPERT_ACTION_KEY not in info and "boom at call 1" in info[EXPERT_ERROR_KEY]
    _, _, _, _, info = env.step(0)
    assert EXPERT_ERROR_KEY not in info and info[EXPERT_ACTION_KEY] in (0, 1)


def test_a_plain_env_raises_the_experts_own_exception():
    env = QueryExpert(gym.make("CartPole-v1"), RaisesAtCall())
    env.reset(seed=0)
    for _ in range(3):
        env.step(0)
    with pytest.raises(RuntimeError, match="boom at call 5"):
        env.step(0)


def _fresh_python(code: str) -> str:
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert result.returncode == 0, result.stderr
    return result.stdout


CLASSIC_IDS = [
    "Acrobot-v1",
    "CartPole-v1",
    "MountainCar-v0",
    "MountainCarContinuous-v0",
    "Pendulum-v1",
]


@pytest.mark.parametrize(
    "first_import",
    ["dagger_gym.experts", "dagger_gym.experts.registry", "dagger_gym.experts.classic_control"],
)
def test_a_fresh_import_lists_every_shipped_expert(first_import):
    code = (
        f"import json, {first_import}\n"
        "from dagger_gym.experts import shipped_experts\n"
        "print(json.dumps(shipped_experts()))"
    )
    table = json.loads(_fresh_python(code))
    assert set(CLASSIC_IDS) <= set(table)
    assert "DaggerGym/Handwriting-v0" in table
    assert all(isinstance(text, str) and text for text in table.values())
    assert (
        "CartPoleExpert" in table["CartPole-v1"]
        and "EnvExpert" in table["DaggerGym/Handwriting-v0"]
    )


def test_shipped_experts_build_the_expert_of_their_task():
    for env_id in CLASSIC_IDS:
        expert = expert_for(env_id)
        assert type(expert).__name__ in shipped_experts()[env_id]
        assert expert.action_space == gym.make(env_id).action_space


def test_a_registered_expert_wins_and_is_not_listed_as_shipped():
    mine = CallableExpert(lambda obs: np.zeros(len(obs), int), gym.spaces.Discrete(2))
    register_expert("MyTask-v0", lambda: mine)
    assert expert_for("MyTask-v0") is mine
    assert "MyTask-v0" not in shipped_experts()


@pytest.mark.parametrize("expert_id", ["CartPole-v1", "Pendulum-v1"])
def test_a_pickled_expert_still_checks_its_labels(expert_id):
    import copy
    import pickle

    import cloudpickle

    expert = expert_for(expert_id)
    for clone in (pickle.loads(pickle.dumps(expert)), cloudpickle.loads(cloudpickle.dumps(expert))):
        assert clone.action_space == expert.action_space
        with pytest.raises(ExpertError, match="not"):
            clone.check_labels(np.full((2, *expert.action_space.shape), np.nan), 2)
    assert (
        copy.deepcopy(expert)
        .label_batch(np.zeros((3, *gym.make(expert_id).observation_space.shape)))
        .shape[0]
        == 3
    )


def test_an_error_labelling_the_terminal_observation_is_raised_too():
    def refuses_fallen_poles(obs):
        if np.any(np.abs(obs[:, 2]) > 0.2095):  # CartPole-v1 ends the episode past this angle
            raise RuntimeError("the pole has fallen")
        return np.zeros(len(obs), dtype=np.int64)

    expert = CallableExpert(refuses_fallen_poles, gym.spaces.Discrete(2))
    venv = make_vec_env(
        "CartPole-v1",
        n_envs=1,
        wrapper_class=QueryExpert,
        wrapper_kwargs={"expert": expert, "defer_errors": True},
    )
    labeller = ExpertLabeller(venv, expert)
    labeller.after_reset(venv.reset())
    with pytest.raises(ExpertError, match="the pole has fallen") as error:
        for _ in range(500):
            obs, _, dones, infos = venv.step(np.zeros(1, dtype=int))  # push left until it falls
            labeller.after_step(obs, infos, dones)
    assert dones[0] and "after the step that ended its episode" in str(error.value)
    venv.close()


class _BrokenPrivilegedEnv(gym.Env):
    """An env whose own expert_action() raises (a privileged expert with a bug)."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(2, dtype=np.float32), {}

    def step(self, action):
        return np.zeros(2, dtype=np.float32), 0.0, False, False, {}

    def expert_action(self):
        raise RuntimeError("planner bug")


def test_a_dead_worker_of_an_unwrapped_vecenv_says_how_to_see_the_traceback():
    from dagger_gym.experts import EnvExpert

    env = SubprocVecEnv([_BrokenPrivilegedEnv, _BrokenPrivilegedEnv], start_method="fork")
    try:
        labeller = ExpertLabeller(env, EnvExpert(env.action_space))
        with pytest.raises(ExpertError, match=r"worker died.*defer_errors=True"):
            labeller.after_reset(env.reset())
    finally:
        for remote in env.remotes:  # the workers are dead: close the pipes, not the workers
            remote.close()
