"""Every registered dagger-gym env: the API checkers, an expert, state cloning, task metrics.

These are the conventions every task follows (``docs/adding-a-task.md``). The ids come from the
registry and each env's arguments from its class (``smoke_test_kwargs``), so a new task is
tested here without editing this file.
"""

from __future__ import annotations

import copy

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from support import assert_same, make_task, task_ids

from dagger_gym.envs import FAMILIES
from dagger_gym.envs.cloning import GENERATOR_KEY, SupportsStateCloning
from dagger_gym.info_keys import TASK_METRICS_KEY

IDS = task_ids()


def test_every_family_registers_ids():
    families = {gym.spec(env_id).entry_point.split(".")[2] for env_id in IDS}
    assert families == set(FAMILIES), "each family of dagger_gym.envs.FAMILIES registers its ids"


@pytest.mark.parametrize("env_id", IDS)
def test_the_entry_point_lies_in_a_listed_family(env_id):
    module = gym.spec(env_id).entry_point.split(":")[0].split(".")
    assert module[:2] == ["dagger_gym", "envs"] and module[2] in FAMILIES, (
        f"{env_id}'s entry point {gym.spec(env_id).entry_point} is not in a family of "
        "dagger_gym.envs.FAMILIES: add the family there."
    )


@pytest.mark.parametrize("env_id", IDS)
def test_env_conforms(env_id):
    env = make_task(env_id)
    gymnasium_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)
    assert isinstance(env.unwrapped, SupportsStateCloning)
    assert env.action_space.contains(
        np.asarray(env.reset(seed=0) and env.unwrapped.expert_action())
    )


@pytest.mark.parametrize("env_id", IDS)
def test_restoring_a_state_replays_the_same_future(env_id):
    env = make_task(env_id)
    env.reset(seed=3)
    env.action_space.seed(3)  # the same actions every run: the test cannot flake
    if any(env.step(env.action_space.sample())[2:4]):  # an episode ended by the first action
        env.reset(seed=4)
    state = env.unwrapped.get_state()
    assert isinstance(state, dict) and GENERATOR_KEY in state, (
        f"{env_id}: get_state() returns a dict holding the random generator's state under "
        f"dagger_gym.envs.cloning.GENERATOR_KEY ({GENERATOR_KEY!r})."
    )
    actions = [env.action_space.sample() for _ in range(5)]

    def replay():
        out = []
        for action in actions:
            obs, reward, terminated, truncated, _ = env.step(action)
            out.append((copy.deepcopy(obs), reward, terminated, truncated))
            if terminated or truncated:
                break
        return out

    first = replay()
    env.unwrapped.set_state(state)
    assert_same(first, replay())


def _is_number(value: object) -> bool:
    return isinstance(value, (bool, int, float, np.bool_, np.number))


@pytest.mark.parametrize("env_id", IDS)
def test_task_metrics_arrive_at_the_episode_end_only(env_id):
    env = make_task(env_id)
    keys = getattr(env.unwrapped, "task_metric_keys", None)
    assert isinstance(keys, tuple), (
        f"{env_id}: {type(env.unwrapped).__qualname__} declares no `task_metric_keys` (a tuple "
        f"of the keys of info[{TASK_METRICS_KEY!r}] at an episode's end; see "
        "docs/adding-a-task.md)."
    )
    env.reset(seed=0)
    env.action_space.seed(0)
    limit = env.spec.max_episode_steps or 10_000
    for _ in range(limit):
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        if terminated or truncated:
            break
        assert TASK_METRICS_KEY not in info, f"{env_id}: task metrics before the episode's end"
    else:
        pytest.fail(f"{env_id}: no episode end within {limit} random steps")
    if not keys:
        assert TASK_METRICS_KEY not in info
        return
    metrics = info[TASK_METRICS_KEY]
    assert sorted(metrics) == sorted(keys), f"{env_id}: {sorted(metrics)} != task_metric_keys"
    assert all(_is_number(value) for value in metrics.values()), metrics
