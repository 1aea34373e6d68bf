"""SMILe, SEARN, forward training and AggreVaTe: what users rely on."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.evaluation import evaluate_policy

from dagger_gym.experts import CallableExpert, EnvExpert, expert_for
from dagger_gym.policies import MixturePolicy, NonStationaryPolicy
from dagger_gym.trainers import SEARN, AggreVaTe, ForwardTraining, SMILe


def _score(model, env_id: str = "CartPole-v1", episodes: int = 20) -> float:
    env = gym.make(env_id)
    env.reset(seed=2024)
    mean, _ = evaluate_policy(model, env, n_eval_episodes=episodes, deterministic=True)
    return float(mean)


def _counting_cartpole_expert() -> tuple[CallableExpert, dict[str, int]]:
    shipped = expert_for("CartPole-v1")
    calls = {"n": 0}

    def label(obs: np.ndarray) -> np.ndarray:
        calls["n"] += len(obs)
        return shipped.label_batch(obs)

    return CallableExpert(label, gym.spaces.Discrete(2)), calls


# ---------------------------------------------------------------------- learning on CartPole
@pytest.mark.slow
def test_smile_reaches_the_expert_within_3000_labels():
    model = SMILe(
        "MlpPolicy",
        "CartPole-v1",
        alpha=0.3,
        steps_per_round=500,
        seed=0,
        n_eval_episodes=5,
        learner_kwargs={"gradient_steps": 500},
    )
    model.learn(3000)
    assert len(model.dataset) == 3000
    assert _score(model) >= 475


@pytest.mark.slow
def test_searn_reaches_the_expert_within_1500_labels():
    # The cheap cost (0 for the expert's action, 1 for the others); rollouts are tested below.
    model = SEARN(
        "MlpPolicy",
        "CartPole-v1",
        alpha=0.5,
        cost_estimate="expert",
        steps_per_round=500,
        seed=0,
        n_eval_episodes=5,
        learner_kwargs={"gradient_steps": 500},
    )
    model.learn(1500)
    assert len(model.dataset) == 1500
    assert _score(model) >= 475


@pytest.mark.slow
def test_forward_training_reaches_the_expert_within_2500_labels():
    model = ForwardTraining(
        "MlpPolicy",
        "CartPole-v1",
        steps_per_policy=50,
        steps_per_round=250,
        seed=0,
        n_eval_episodes=0,
        learner_kwargs={"gradient_steps": 300},
    )
    model.learn(100_000)
    assert model._round == 10 and len(model.dataset) == 2500  # 10 blocks of 50 steps
    assert model.num_timesteps < 100_000  # stopped after the last block
    # Every round's data lie in its own block of time steps.
    for block in range(10):
        steps = model.dataset.steps[model.dataset.round_indices(block + 1)]
        assert steps.min() >= 50 * block and steps.max() < 50 * (block + 1)
    assert _score(model) >= 475


@pytest.mark.slow
def test_aggrevate_reaches_the_expert_within_600_cost_vectors():
    model = AggreVaTe(
        "MlpPolicy",
        "CartPole-v1",
        steps_per_round=1000,
        sample_probability=0.1,
        rollout_horizon=100,
        seed=0,
        n_eval_episodes=5,
        learner_kwargs={"gradient_steps": 300},
    )
    model.learn(5000)
    assert len(model.dataset) <= 600 and model.dataset.costs.shape == (len(model.dataset), 2)
    assert _score(model) >= 475


# ---------------------------------------------------------------------- the returned policies
@pytest.mark.parametrize("trainer", [SMILe, SEARN])
def test_returned_mixture_never_calls_the_expert(trainer):
    expert, calls = _counting_cartpole_expert()
    kwargs = {"cost_estimate": "expert"} if trainer is SEARN else {}
    model = trainer(
        "MlpPolicy",
        "CartPole-v1",
        expert=expert,
        alpha=0.5,
        steps_per_round=300,
        seed=0,
        n_eval_episodes=0,
        learner_kwargs={"gradient_steps": 50},
        **kwargs,
    )
    model.learn(900)
    assert isinstance(model.policy, MixturePolicy) and model.policy.n_components == 3
    assert model.policy.expert_weight == pytest.approx(0.5**3)  # kept for collection only
    calls["n"] = 0
    evaluate_policy(model, gym.make("CartPole-v1"), n_eval_episodes=3)
    model.predict(np.zeros((5, 4), dtype=np.float32))
    assert calls["n"] == 0


def test_smile_weights_follow_the_reference():
    model = SMILe(
        "MlpPolicy",
        "CartPole-v1",
        alpha=0.2,
        steps_per_round=100,
        seed=0,
        n_eval_episodes=0,
        learner_kwargs={"gradient_steps": 10},
    )
    model.learn(400)
    expert, learned = model.policy.component_probabilities()
    alpha = 0.2
    assert expert == pytest.approx((1 - alpha) ** 4)
    np.testing.assert_allclose(learned, [alpha * (1 - alpha) ** (j - 1) for j in range(1, 5)])
    # Round n ran pi^(n-1): the expert acted with probability (1 - alpha)^(n-1).
    fractions = [row["expert_action_fraction"] for row in model.round_history]
    assert fractions[0] == 1.0 and fractions[1] == pytest.approx(0.8, abs=0.12)


def test_smile_save_load_gives_identical_predictions(tmp_path):
    model = SMILe(
        "MlpPolicy",
        "CartPole-v1",
        alpha=0.5,
        steps_per_round=200,
        seed=0,
        n_eval_episodes=0,
        learner_kwargs={"gradient_steps": 20},
    )
    model.learn(600)
    model.save(tmp_path / "smile")
    loaded = SMILe.load(tmp_path / "smile")
    assert loaded.policy.n_components == 3
    obs = np.random.default_rng(0).normal(size=(256, 4)).astype(np.float32)
    model.policy.reseed(3)
    loaded.policy.reseed(3)
    np.testing.assert_array_equal(
        model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    )
    np.testing.assert_allclose(model.policy.weights, loaded.policy.weights)


def test_forward_training_save_load_and_time_steps(tmp_path):
    model = ForwardTraining(
        "MlpPolicy",
        "CartPole-v1",
        horizon=40,
        steps_per_policy=20,
        steps_per_round=60,
        seed=0,
        n_eval_episodes=0,
        learner_kwargs={"gradient_steps": 20},
    )
    model.learn(10_000)
    assert isinstance(model.policy, NonStationaryPolicy) and model.policy.horizon == 2
    model.save(tmp_path / "forward")
    loaded = ForwardTraining.load(tmp_path / "forward")
    obs = np.random.default_rng(0).normal(size=(8, 4)).astype(np.float32)
    for t in (0, 19, 20, 39, 100):
        state = (np.full(8, t),)
        np.testing.assert_array_equal(
            model.predict(obs, state=state, deterministic=True)[0],
            loaded.predict(obs, state=state, deterministic=True)[0],
        )


@pytest.mark.parametrize(
    "make",
    [
        lambda: SMILe(
            "MlpPolicy",
            "CartPole-v1",
            alpha=0.5,
            steps_per_round=200,
            seed=4,
            n_eval_episodes=0,
            learner_kwargs={"gradient_steps": 20},
        ),
        lambda: SEARN(
            "MlpPolicy",
            "CartPole-v1",
            alpha=0.5,
            steps_per_round=200,
            rollout_fraction=0.1,
            rollout_horizon=10,
            seed=4,
            n_eval_episodes=0,
            learner_kwargs={"gradient_steps": 20},
        ),
        lambda: ForwardTraining(
            "MlpPolicy",
            "CartPole-v1",
            horizon=60,
            steps_per_policy=20,
            steps_per_round=100,
            seed=4,
            n_eval_episodes=0,
            learner_kwargs={"gradient_steps": 20},
        ),
        lambda: AggreVaTe(
            "MlpPolicy",
            "CartPole-v1",
            steps_per_round=200,
            sample_probability=0.2,
            rollout_horizon=10,
            seed=4,
            n_eval_episodes=0,
            learner_kwargs={"gradient_steps": 20},
        ),
    ],
    ids=["SMILe", "SEARN", "ForwardTraining", "AggreVaTe"],
)
def test_seeded_runs_are_identical(make):
    a, b = make().learn(600), make().learn(600)
    np.testing.assert_array_equal(a.dataset.observations, b.dataset.observations)
    np.testing.assert_array_equal(a.dataset.actions, b.dataset.actions)
    if a.dataset.costs is not None:
        np.testing.assert_array_equal(a.dataset.costs, b.dataset.costs)
    for (name, pa), (_, pb) in zip(
        a.policy.state_dict().items(), b.policy.state_dict().items(), strict=True
    ):
        assert torch.equal(pa, pb), name


# ---------------------------------------------------------------------- SEARN's rollout costs
class ChainEnv(gym.Env):
    """A deterministic chain: position 0..5; action 1 moves right (reward = new position),
    action 0 stays (reward 0.5). Five steps. The observation is the whole state."""

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(0, 10, (2,), dtype=np.float32)
        self.action_space = gym.spaces.Discrete(2)
        self.position, self.t = 0, 0

    def _obs(self) -> np.ndarray:
        return np.array([self.position, self.t], dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.position, self.t = 0, 0
        return self._obs(), {}

    def step(self, action: Any):
        reward = float(self.position + 1) if action == 1 else 0.5
        self.position += int(action)
        self.t += 1
        return self._obs(), reward, self.t >= 5, False, {}

    def expert_action(self) -> int:
        return 1 if self.position < 3 else 0  # deliberately not optimal past position 3

    def get_state(self) -> tuple[int, int]:
        return self.position, self.t

    def set_state(self, state: tuple[int, int]) -> None:
        self.position, self.t = state


def _direct_cost_to_go(position: int, t: int, first_action: int) -> float:
    env = ChainEnv()
    env.reset()
    env.set_state((position, t))
    total, action, done = 0.0, first_action, False
    while not done:
        _, reward, done, _, _ = env.step(action)
        total += reward
        action = env.expert_action()
    return -total


def test_searn_rollout_costs_equal_a_direct_computation():
    gym.register("DaggerGymTest/Chain-v0", entry_point=ChainEnv, max_episode_steps=5)
    try:
        env = gym.make("DaggerGymTest/Chain-v0")
        model = SEARN(
            "MlpPolicy",
            env,
            expert=EnvExpert(env.action_space),
            alpha=0.5,
            steps_per_round=10,
            rollout_fraction=1.0,
            rollout_horizon=None,  # exact costs-to-go, to the episode's end
            tie_break=0.0,
            seed=0,
            n_eval_episodes=0,
            learner_kwargs={"gradient_steps": 5},
        )
        model.learn(10)  # round 1 runs h_0 = the expert, so the rollouts follow the expert
    finally:
        gym.registry.pop("DaggerGymTest/Chain-v0")
    data = model.dataset
    assert len(data) == 10
    for (position, t), costs in zip(data.observations.astype(int), data.costs, strict=True):
        expected = [_direct_cost_to_go(position, t, a) for a in (0, 1)]
        np.testing.assert_allclose(costs, expected)
    assert np.ptp(data.costs, axis=1).max() > 0  # the chain makes actions differ


def test_searn_refuses_continuous_actions():
    with pytest.raises(TypeError, match="needs a Discrete action space.*Use DAgger or SMILe"):
        SEARN("MlpPolicy", "Pendulum-v1")
    with pytest.raises(TypeError, match="Discrete action space"):
        AggreVaTe("MlpPolicy", "Pendulum-v1")


def test_smile_trains_on_continuous_actions():
    model = SMILe(
        "MlpPolicy",
        "Pendulum-v1",
        alpha=0.5,
        steps_per_round=200,
        seed=0,
        n_eval_episodes=0,
        learner_kwargs={"gradient_steps": 100},
    )
    model.learn(400)
    actions, _ = model.predict(np.zeros((3, 3), dtype=np.float32))
    assert actions.shape == (3, 1) and actions.dtype == np.float32
    # Each learned component regresses the expert's torques: it must beat the best constant.
    data = model.dataset
    constant_error = np.abs(data.actions - np.median(data.actions)).mean()
    for component in range(model.policy.n_components):
        indices = np.full(len(data), component)
        predicted = model.policy.predict_components(data.observations, indices, deterministic=True)
        error = np.abs(predicted - data.actions).mean()
        assert error < 0.85 * constant_error, (component, error, constant_error)


def test_aggrevate_uniform_exploration_observes_one_cost_per_state():
    model = AggreVaTe(
        "MlpPolicy",
        "CartPole-v1",
        exploration="uniform",
        steps_per_round=300,
        sample_probability=0.3,
        rollout_horizon=20,
        seed=0,
        n_eval_episodes=0,
        learner_kwargs={"gradient_steps": 50},
    )
    model.learn(600)
    costs = model.dataset.costs
    observed = ~np.isnan(costs)
    assert len(costs) > 50 and np.all(observed.sum(axis=1) == 1)
    # Both actions get explored, and an observed cost is minus a return of at most 21 steps.
    assert observed.any(axis=0).all() and np.all((costs[observed] <= 0) & (costs[observed] >= -21))
    assert np.isfinite(model.round_history[-1]["train_loss"])


def test_cost_regression_fits_the_observed_costs():
    from dagger_gym.learners import action_scores, cost_regression_losses

    model = AggreVaTe("MlpPolicy", "CartPole-v1", steps_per_round=10, n_eval_episodes=0, seed=0)
    policy = model.policy
    obs = torch.zeros((4, 4))
    costs = torch.tensor(
        [[-3.0, float("nan")], [float("nan"), -1.0], [-2.0, float("nan")], [-2.0, -5.0]]
    )
    optimizer = torch.optim.Adam(policy.parameters(), lr=0.01)
    for _ in range(300):
        loss = cost_regression_losses(policy, {"obs": obs, "costs": costs}, scale=1.0).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    scores = action_scores(policy, obs)[0].detach()
    # Same observation for all rows: each action's score fits the mean of minus its observed
    # costs, a row weighing 1 / (its observed entries): (3 + 2 + 2/2) / 2.5 and (1 + 5/2) / 1.5.
    np.testing.assert_allclose(scores.numpy(), [2.4, 3.5 / 1.5], atol=0.05)
