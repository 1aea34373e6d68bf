"""Finite MDPs: (optimistic) value iteration, RiverSwim, GridWorld, OptimisticSysID."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from scipy.optimize import linprog
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

from dagger_gym.control.mdp import (
    optimistic_relative_value_iteration,
    optimistic_transitions,
    optimistic_value_iteration,
    policy_average_cost,
    policy_values,
    relative_value_iteration,
    value_iteration,
)
from dagger_gym.envs.mdp import GridWorldEnv, RiverSwimEnv, registration
from dagger_gym.envs.mdp.riverswim import RIGHT
from dagger_gym.trainers.loop.round_log import TIME_KEYS
from dagger_gym.trainers.sysid.optimistic import OptimisticSysID, l1_confidence_radius

registration.register()
IDS = ("DaggerGym/RiverSwim-v0", "DaggerGym/GridWorld-v0")


def _random_mdp(seed: int, n_states: int = 5, n_actions: int = 3, sparse: bool = True):
    rng = np.random.default_rng(seed)
    P = rng.dirichlet(np.ones(n_states), size=(n_states, n_actions))
    if sparse:  # zeros in the rows, as empirical models have
        P[rng.random(P.shape) < 0.4] = 0.0
        P[..., 0] += 1e-3
        P /= P.sum(axis=2, keepdims=True)
    return P, rng.normal(size=(n_states, n_actions))


def _all_policies(n_states: int, n_actions: int):
    for actions in itertools.product(range(n_actions), repeat=n_states):
        yield np.array(actions, dtype=np.int64)


def _discounted_lp(P: np.ndarray, C: np.ndarray, gamma: float) -> np.ndarray:
    """max sum V s.t. V(s) <= C(s, a) + gamma P(s, a) V: the optimal V* of a cost MDP."""
    n_states, n_actions, _ = P.shape
    rows = np.repeat(np.eye(n_states), n_actions, axis=0) - gamma * P.reshape(-1, n_states)
    result = linprog(-np.ones(n_states), A_ub=rows, b_ub=C.reshape(-1), bounds=(None, None))
    assert result.status == 0
    return result.x


def _l1_ball_lp(p: np.ndarray, radius: float, V: np.ndarray) -> tuple[float, np.ndarray]:
    """min q.V over the simplex within L1 distance radius of p; variables (q, |q - p|)."""
    n = len(p)
    eye = np.eye(n)
    a_ub = np.block([[eye, -eye], [-eye, -eye], [np.zeros((1, n)), np.ones((1, n))]])
    b_ub = np.concatenate([p, -p, [min(radius, 4.0)]])
    a_eq = np.concatenate([np.ones(n), np.zeros(n)])[None]
    objective = np.concatenate([V, np.zeros(n)])
    result = linprog(objective, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=[1.0], bounds=(0, None))
    assert result.status == 0
    return result.fun, result.x[:n]


# ---------------------------------------------------------------- value iteration


@pytest.mark.parametrize("seed", range(4))
def test_discounted_value_iteration_matches_the_lp_and_its_policy_evaluation(seed):
    P, C = _random_mdp(seed)
    V, policy = value_iteration(P, C, gamma=0.9)
    np.testing.assert_allclose(V, _discounted_lp(P, C, 0.9), atol=1e-7)
    np.testing.assert_allclose(V, policy_values(P, C, policy, 0.9), atol=1e-9)


def test_average_cost_value_iteration_is_the_best_deterministic_policy():
    P, C = _random_mdp(7, n_states=4, n_actions=3, sparse=False)
    gain, bias, policy = relative_value_iteration(P, C)
    gains = [policy_average_cost(P, C, pi) for pi in _all_policies(4, 3)]
    assert gain == pytest.approx(min(gains), abs=1e-9)
    assert policy_average_cost(P, C, policy) == pytest.approx(min(gains), abs=1e-9)
    np.testing.assert_allclose(gain + bias, (C + P @ bias).min(axis=1), atol=1e-8)
    assert bias.min() == 0.0
    np.testing.assert_allclose(value_iteration(P, C)[0], bias)


def test_average_cost_value_iteration_converges_on_a_periodic_chain():
    P = np.zeros((2, 1, 2))
    P[0, 0, 1] = P[1, 0, 0] = 1.0  # period 2: plain relative VI would oscillate
    gain, bias, _ = relative_value_iteration(P, np.array([[1.0], [3.0]]))
    assert gain == pytest.approx(2.0)
    np.testing.assert_allclose(bias, [0.0, 1.0], atol=1e-9)


def test_finite_horizon_value_iteration_is_the_best_time_varying_policy():
    P, C = _random_mdp(3, n_states=2, n_actions=2, sparse=False)
    horizon, gamma = 3, 0.95
    V, policy = value_iteration(P, C, gamma=gamma, horizon=horizon)
    assert V.shape == (horizon + 1, 2) and policy.shape == (horizon, 2)
    np.testing.assert_array_equal(V[horizon], 0.0)
    best = np.full(2, np.inf)
    for plan in itertools.product(list(_all_policies(2, 2)), repeat=horizon):
        value, reach = np.zeros(2), np.eye(2)
        for t, pi in enumerate(plan):
            value += gamma**t * reach @ C[np.arange(2), pi]
            reach = reach @ P[np.arange(2), pi]
        best = np.minimum(best, value)
    np.testing.assert_allclose(V[0], best, atol=1e-12)


# ---------------------------------------------------------------- optimistic value iteration


@pytest.mark.parametrize("seed", range(6))
def test_optimistic_inner_step_solves_the_l1_ball_lp(seed):
    rng = np.random.default_rng(seed)
    P, _ = _random_mdp(seed, n_states=6, n_actions=2)
    V = np.round(rng.normal(size=6), 1)  # rounding makes ties
    radius = np.array([[0.0, 0.05], [0.3, 1.0], [1.9, 2.5], [np.inf, 0.7], [0.2, 0.01], [1.2, 0.4]])
    Q = optimistic_transitions(P, radius, V)
    assert np.all(Q >= 0) and np.allclose(Q.sum(axis=2), 1.0)
    assert np.all(np.abs(Q - P).sum(axis=2) <= radius + 1e-12)
    for s, a in itertools.product(range(6), range(2)):
        optimum, _ = _l1_ball_lp(P[s, a], radius[s, a], V)
        assert Q[s, a] @ V == pytest.approx(optimum, abs=1e-9)


def _lp_optimistic_model(P_hat, radius, V):
    model = np.empty_like(P_hat)
    for s, a in itertools.product(range(P_hat.shape[0]), range(P_hat.shape[1])):
        model[s, a] = _l1_ball_lp(P_hat[s, a], radius[s, a], V)[1]
    return model


@pytest.mark.parametrize("seed", range(3))
def test_optimistic_value_iteration_is_value_iteration_on_the_lp_optimistic_model(seed):
    P_hat, C = _random_mdp(seed)
    radius = np.random.default_rng(seed).uniform(0.0, 1.0, size=C.shape)
    V, policy, P_opt = optimistic_value_iteration(P_hat, C, radius, gamma=0.9)
    model = _lp_optimistic_model(P_hat, radius, V)
    V_lp, policy_lp = value_iteration(model, C, gamma=0.9)
    np.testing.assert_allclose(V, V_lp, atol=1e-6)
    np.testing.assert_array_equal(policy, policy_lp)
    np.testing.assert_allclose(V, value_iteration(P_opt, C, gamma=0.9)[0], atol=1e-8)
    assert np.all(V <= value_iteration(P_hat, C, gamma=0.9)[0] + 1e-9)  # a lower bound


def test_optimistic_average_cost_and_finite_horizon_match_their_lp_models():
    P_hat, C = _random_mdp(11, sparse=False)
    radius = np.full(C.shape, 0.4)
    gain, bias, _, P_opt = optimistic_relative_value_iteration(P_hat, C, radius)
    model = _lp_optimistic_model(P_hat, radius, bias)
    assert relative_value_iteration(model, C)[0] == pytest.approx(gain, abs=1e-7)
    assert gain <= relative_value_iteration(P_hat, C)[0]
    V, _, models = optimistic_value_iteration(P_hat, C, radius, horizon=4)
    assert models.shape == (4, *P_hat.shape)
    for t in range(4):
        model = _lp_optimistic_model(P_hat, radius, V[t + 1])
        np.testing.assert_allclose(V[t], (C + model @ V[t + 1]).min(axis=1), atol=1e-8)


def test_zero_radius_is_plain_value_iteration_and_infinite_radius_jumps_to_the_best_state():
    P, C = _random_mdp(5)
    V, policy, P_opt = optimistic_value_iteration(P, C, 0.0, gamma=0.8)
    np.testing.assert_allclose(V, value_iteration(P, C, gamma=0.8)[0], atol=1e-9)
    np.testing.assert_allclose(P_opt, P)
    V, _, P_opt = optimistic_value_iteration(P, C, np.inf, gamma=0.8)
    np.testing.assert_allclose(P_opt[..., np.argmin(V)], 1.0)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda P, C: value_iteration(P * 1.1, C, gamma=0.9), r"sums to 1.1.*normalise"),
        (lambda P, C: value_iteration(P[:, :, :-1], C, gamma=0.9), r"shape \(S, A, S\)"),
        (lambda P, C: value_iteration(P, C[:, :-1], gamma=0.9), r"C must have shape"),
        (lambda P, C: value_iteration(P, C, gamma=1.0), r"gamma must be in \[0, 1\)"),
        (lambda P, C: value_iteration(P, C, horizon=0), r"horizon must be a positive int"),
        (lambda P, C: optimistic_value_iteration(P, C, -0.1, gamma=0.9), r"radius must be >= 0"),
        (lambda P, C: optimistic_value_iteration(P, C, np.ones(3), gamma=0.9), r"radius must"),
        (lambda P, C: value_iteration(P, C * np.nan, gamma=0.9), r"finite"),
    ],
)
def test_bad_inputs_are_refused_with_the_problem_named(call, match):
    P, C = _random_mdp(0)
    with pytest.raises(ValueError, match=match):
        call(P, C)


# ---------------------------------------------------------------- envs


@pytest.mark.parametrize("env_id", IDS)
def test_envs_pass_the_gymnasium_and_sb3_checkers(env_id):
    env = gym.make(env_id).unwrapped
    gymnasium_check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=False)


def _trajectory(env: gym.Env, seed: int, n: int = 300) -> list:
    out = [env.reset(seed=seed)[0]]
    for t in range(n):
        obs, reward, terminated, truncated, _ = env.step(t % env.action_space.n)
        out.append((obs, reward, terminated, truncated))
        if terminated or truncated:
            out.append(env.reset()[0])
    return out


@pytest.mark.parametrize("env_id", IDS)
def test_envs_are_deterministic_given_the_seed(env_id):
    assert _trajectory(gym.make(env_id), 3) == _trajectory(gym.make(env_id), 3)
    assert _trajectory(gym.make(env_id), 3) != _trajectory(gym.make(env_id), 4)


@pytest.mark.parametrize("env_id", IDS)
def test_envs_clone_and_replay(env_id):
    env = gym.make(env_id)
    env.reset(seed=1)
    for _ in range(5):
        env.step(1)
    snapshot = env.unwrapped.get_state()
    first = [env.step(t % 2)[:3] for t in range(50)]
    env.unwrapped.set_state(snapshot)
    assert [env.step(t % 2)[:3] for t in range(50)] == first
    with pytest.raises(ValueError, match="get_state"):
        env.unwrapped.set_state({"state": 0})


def test_empirical_transitions_match_the_published_matrix():
    env = RiverSwimEnv()
    env.reset(seed=0)
    counts = np.zeros((6, 6))
    for _ in range(20_000):
        state = env.state
        counts[state, env.step(RIGHT)[0]] += 1
    rows = counts / counts.sum(axis=1, keepdims=True)
    np.testing.assert_allclose(rows, env.transition_matrix[:, RIGHT], atol=0.03)


def test_riverswim_optimum_is_swimming_right_everywhere():
    env = RiverSwimEnv()
    np.testing.assert_array_equal(env.optimal_policy, RIGHT)
    right = np.full(6, RIGHT)
    gains = [
        policy_average_cost(env.transition_matrix, env.cost_matrix, pi)
        for pi in _all_policies(6, 2)
    ]
    assert env.optimal_average_cost == pytest.approx(min(gains), abs=1e-12)
    assert env.optimal_average_cost == pytest.approx(
        policy_average_cost(env.transition_matrix, env.cost_matrix, right), abs=1e-12
    )
    assert env.uniform_average_cost > 0.5 * env.optimal_average_cost  # far from optimal
    env.reset(seed=0)
    assert env.expert_action() == RIGHT


def test_gridworld_optimum_is_the_shortest_expected_trip():
    env = GridWorldEnv(rows=2, columns=3, slip=0.3)
    steps = [env.steps_to_goal(pi)[0] for pi in _all_policies(6, 4)]
    best = min(steps)
    assert env.optimal_steps_to_goal[0] == pytest.approx(best, abs=1e-9)
    assert env.optimal_average_cost == pytest.approx(best / (best + 1), abs=1e-9)  # renewal


@pytest.mark.parametrize("env_id", IDS)
def test_envs_render_the_current_state(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0, options={"state": 0})
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3
    cell = env.unwrapped.cell_pixels
    assert tuple(image[cell // 2, cell // 2]) == (40, 60, 160)  # state 0, top-left
    assert tuple(image[cell // 2, cell + cell // 2]) != (40, 60, 160)
    with pytest.raises(ValueError, match="render_mode must be one of"):
        type(env.unwrapped)(render_mode="video")


def test_gridworld_terminates_at_the_goal():
    env = GridWorldEnv(rows=1, columns=2, slip=0.0)
    assert env.reset(seed=0)[0] == 0
    assert env.step(1) == (1, -1.0, True, False, {"cost": 1.0})


# ---------------------------------------------------------------- OptimisticSysID


def _gap_regret(model: OptimisticSysID, env: RiverSwimEnv) -> np.ndarray:
    """Cumulative sum of the optimal policy's advantage over the actions taken (no noise)."""
    h, g = env.optimal_bias, env.optimal_average_cost
    gap = env.cost_matrix + env.transition_matrix @ h - h[:, None] - g
    visited = np.array(model.visited)
    return np.cumsum(gap[visited[:, 0], visited[:, 1]])


@pytest.mark.parametrize("seed", [0, 1])
def test_optimistic_sysid_learns_riverswim_with_sublinear_regret(seed):
    budget = 200_000  # the thresholds hold with margin over seeds 0-15 (benchmark prints more)
    model = OptimisticSysID(gym.make("DaggerGym/RiverSwim-v0"), seed=seed).learn(budget)
    env = model.env.unwrapped
    optimum, uniform = env.optimal_average_cost, env.uniform_average_cost
    second_half = np.mean(model.step_costs[budget // 2 :])
    assert second_half - optimum < 0.1 * (uniform - optimum)
    regret = _gap_regret(model, env)
    first, second = regret[budget // 2 - 1], regret[-1] - regret[budget // 2 - 1]
    assert first > 100 and second < first / 2  # linear regret would make them equal
    np.testing.assert_array_equal(model.certainty_equivalent_policy(), env.optimal_policy)
    last = model.round_history[-1]
    assert last["timesteps"] == budget
    assert last["regret"] == pytest.approx(np.sum(model.step_costs) - budget * optimum)
    assert last["optimistic_average_cost"] < optimum  # optimism: a lower bound on g*


def test_optimistic_sysid_is_deterministic_and_predicts_like_sb3():
    def run():
        return OptimisticSysID("DaggerGym/GridWorld-v0", replan="episode", seed=2).learn(3_000)

    first, second = run(), run()

    def untimed(history):  # every trainer's rounds log their wall-clock times too
        return [{k: v for k, v in row.items() if k not in TIME_KEYS} for row in history]

    assert untimed(first.round_history) == untimed(second.round_history)
    assert len(first.round_history) > 1
    assert first.visited == second.visited
    actions, state = first.predict(np.array([0, 5]))
    np.testing.assert_array_equal(actions, first.policy[[0, 5]])
    assert state is None
    evaluation_env = Monitor(gym.make("DaggerGym/GridWorld-v0"))
    mean, _ = evaluate_policy(first, evaluation_env, n_eval_episodes=3)
    assert mean < 0


def test_optimistic_sysid_refuses_bad_input():
    with pytest.raises(TypeError, match="Discrete observations"):
        OptimisticSysID(gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match="delta"):
        OptimisticSysID(RiverSwimEnv(), delta=1.5)
    with pytest.raises(ValueError, match="replan"):
        OptimisticSysID(RiverSwimEnv(), replan="epoch")
    with pytest.raises(ValueError, match="cost_matrix"):
        OptimisticSysID(RiverSwimEnv(), cost_matrix=np.zeros((6, 3)))


def test_confidence_radius_is_the_references_formula():
    visits = np.array([[0, 1], [4, 100]])
    radius = l1_confidence_radius(visits, n_states=2, n_actions=2, timesteps=10, delta=0.1)
    c = 2 * 2 * np.log(2) + 2 * np.log(2 * 2 * 10 / 0.1)
    np.testing.assert_allclose(radius, [[np.inf, np.sqrt(c)], [np.sqrt(c / 4), np.sqrt(c / 100)]])
