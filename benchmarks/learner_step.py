"""Milliseconds per gradient step: the default learner (warm_ftl) against a plain torch loop.

Same batch (64 samples of a 5,000-sample CartPole-shaped dataset), same network (SB3's
``MlpPolicy`` actor: 4 -> 64 -> 64 -> 2, tanh), same optimizer (Adam, lr 3e-4, eps 1e-5, as SB3
builds it), same loss (cross-entropy of the expert's action), single-threaded torch. Rows:

- (a) a plain torch loop, with the learner's gradient clipping (``max_grad_norm=10``) and without;
- (b) the learner as it was before its batches were cached and its loss skipped the
  distribution object (kept here as ``LegacyWarmStartFTL``, the old loop verbatim);
- (c) the learner now;
- the same loops with Adam's ``foreach`` implementation (``policy_kwargs={"optimizer_kwargs":
  {"foreach": True}}`` in a trainer), which is not torch's default on the CPU.

Each figure is the best of ``--repeats`` runs of ``--steps`` steps (the least disturbed by other
load on the machine); the ratio is to (a) with clipping.

    python benchmarks/learner_step.py [--steps 2000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn

from dagger_gym.data import AggregatedDataset
from dagger_gym.learners import WarmStartFTL
from dagger_gym.learners.losses import batch_to_torch

N_SAMPLES, BATCH_SIZE, LEARNING_RATE = 5000, 64, 3e-4


def _dataset() -> tuple[AggregatedDataset, gym.Env]:
    env = gym.make("CartPole-v1")
    rng = np.random.default_rng(0)
    obs = rng.normal(scale=0.5, size=(N_SAMPLES, 4)).astype(np.float32)
    labels = (obs[:, 2] + 0.5 * obs[:, 3] > 0).astype(np.int64)  # the usual pole rule
    dataset = AggregatedDataset(env.observation_space, env.action_space)
    dataset.extend(
        obs, labels, round_number=1, episodes=np.zeros(N_SAMPLES), steps=np.arange(N_SAMPLES)
    )
    return dataset, env


def _legacy_loss(policy: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
    """The loss as it was: through SB3's Categorical distribution."""
    return -policy.get_distribution(batch["obs"]).log_prob(batch["actions"])  # type: ignore[operator]


class LegacyWarmStartFTL(WarmStartFTL):
    """The learner's gradient steps before the change (numpy batches, distribution loss)."""

    def _gradient_steps(
        self,
        dataset: AggregatedDataset,
        pool: np.ndarray,
        n_steps: int,
        penalty: Callable[[], torch.Tensor] | None = None,
    ) -> float:
        policy, optimizer = self._policy(), self._optimizer()
        policy.train(True)
        tail, recent = max(1, n_steps // 10), []
        for step in range(n_steps):
            indices = pool[self.rng.integers(0, len(pool), size=min(self.batch_size, len(pool)))]
            batch = batch_to_torch(dataset.get(np.sort(indices)), self.device)
            losses = _legacy_loss(policy, batch)
            weights = batch["weights"]
            loss = (losses * weights).sum() / weights.sum().clamp_min(1e-12)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if self.max_grad_norm is not None:
                nn.utils.clip_grad_norm_(policy.parameters(), self.max_grad_norm)
            optimizer.step()
            if step >= n_steps - tail:
                recent.append(float(loss.detach()))
        policy.train(False)
        return float(np.mean(recent))


def plain_loop(dataset: AggregatedDataset, clip: bool, foreach: bool) -> Callable[[int], None]:
    """A plain torch training loop on tensors of the whole dataset."""
    net = nn.Sequential(nn.Linear(4, 64), nn.Tanh(), nn.Linear(64, 64), nn.Tanh(), nn.Linear(64, 2))
    optimizer = torch.optim.Adam(
        net.parameters(), lr=LEARNING_RATE, eps=1e-5, foreach=foreach or None
    )
    obs = torch.as_tensor(dataset.observations)
    actions = torch.as_tensor(dataset.actions)
    parameters = list(net.parameters())

    def run(n_steps: int) -> None:
        for _ in range(n_steps):
            index = torch.randint(len(obs), (BATCH_SIZE,))
            loss = nn.functional.cross_entropy(net(obs[index]), actions[index])
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if clip:
                nn.utils.clip_grad_norm_(parameters, 10.0)
            optimizer.step()

    return run


def learner_loop(
    dataset: AggregatedDataset, env: gym.Env, learner: WarmStartFTL, foreach: bool
) -> Callable[[int], None]:
    """The learner's gradient steps on an SB3 MlpPolicy, as a trainer attaches it."""
    kwargs = {"optimizer_kwargs": {"foreach": True}} if foreach else {}
    policy = ActorCriticPolicy(
        env.observation_space, env.action_space, lambda _: LEARNING_RATE, **kwargs
    )
    learner.setup(policy, policy.optimizer, seed=0)
    pool = np.arange(len(dataset))
    return lambda n_steps: learner._gradient_steps(dataset, pool, n_steps)


def best_ms_per_step(
    runs: dict[str, Callable[[int], None]], steps: int, repeats: int
) -> dict[str, float]:
    """Best time per step of each run; repeats are interleaved so that load hits all alike."""
    best = {name: float("inf") for name in runs}
    for run in runs.values():
        run(200)  # warm-up: allocator, Adam state
    for _ in range(repeats):
        for name, run in runs.items():
            tic = time.perf_counter()
            run(steps)
            best[name] = min(best[name], (time.perf_counter() - tic) / steps * 1e3)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    dataset, env = _dataset()
    runs = {
        "(a) plain torch loop, clipped": plain_loop(dataset, clip=True, foreach=False),
        "(a) plain torch loop, no clipping": plain_loop(dataset, clip=False, foreach=False),
        "(b) warm_ftl before": learner_loop(dataset, env, LegacyWarmStartFTL(), False),
        "(c) warm_ftl now": learner_loop(dataset, env, WarmStartFTL(), False),
        "(a) plain, clipped, foreach Adam": plain_loop(dataset, clip=True, foreach=True),
        "(c) warm_ftl now, foreach Adam": learner_loop(dataset, env, WarmStartFTL(), True),
    }
    best = best_ms_per_step(runs, args.steps, args.repeats)
    reference = best["(a) plain torch loop, clipped"]
    print(f"batch {BATCH_SIZE}, {args.steps} steps x {args.repeats} repeats (best), 1 thread\n")
    print(f"{'loop':<36}  {'ms/step':>8}  {'x (a) clipped':>13}")
    for name, ms in best.items():
        print(f"{name:<36}  {ms:>8.3f}  {ms / reference:>13.2f}")


if __name__ == "__main__":
    main()
