"""The gates' own small models: a classifier of where the learner errs, a critic of risk.

SafeDAgger's safety policy and LazyDAgger's discrepancy classifier predict, from the state
alone, whether the learner's action is far from the expert's (Zhang & Cho 2017; Hoque et al.
2021). ThriftyDAgger's risk is one minus a Q-function of task success (Hoque et al., CoRL 2021).
Both are small MLPs on the flattened observation (and the action, for the critic), fitted with
Adam on every example so far at the end of each round, warm-started from the round before.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn

__all__ = ["BinaryMLP", "flat_observations", "risk_targets"]


def flat_observations(space: gym.Space[Any], obs: Any) -> np.ndarray:
    """A batch of observations as float32 rows (Dict keys in order; uint8 images scaled)."""
    if isinstance(space, gym.spaces.Dict):
        parts = [flat_observations(space[key], obs[key]) for key in space.spaces]
        return np.concatenate(parts, axis=1)
    array = np.asarray(obs)
    rows = array.reshape(len(array), -1).astype(np.float32)
    if array.dtype == np.uint8:
        rows /= 255.0
    return rows


def risk_targets(failures: np.ndarray, gamma: float) -> np.ndarray:
    """Discounted risk of one episode's steps: ``gamma ** k`` for the next failure k steps on.

    Args:
        failures: Per step of the episode, whether it ended in a failure.
        gamma: The discount (how far ahead a failure counts).

    Returns:
        One target per step, 0 where no failure follows.
    """
    targets = np.zeros(len(failures), dtype=np.float32)
    following = 0.0
    for step in range(len(failures) - 1, -1, -1):
        following = 1.0 if failures[step] else gamma * following
        targets[step] = following
    return targets


class BinaryMLP:
    """A probability from a feature row: an MLP with a sigmoid, fitted by cross-entropy.

    Features are standardised with the statistics of the data of each fit.

    Args:
        n_features: Length of a feature row.
        hidden: Widths of the hidden layers.
        seed: Seed of the weights and minibatches.
    """

    def __init__(self, n_features: int, hidden: tuple[int, ...] = (64, 64), seed: int = 0) -> None:
        generator = torch.Generator().manual_seed(seed)
        layers: list[nn.Module] = []
        width = n_features
        for size in hidden:
            layers += [nn.Linear(width, size), nn.Tanh()]
            width = size
        layers.append(nn.Linear(width, 1))
        self.net = nn.Sequential(*layers)
        with torch.no_grad():
            for parameter in self.net.parameters():
                if parameter.dim() > 1:
                    nn.init.orthogonal_(parameter, generator=generator)
                else:
                    parameter.zero_()
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=1e-3)
        self.rng = np.random.default_rng(seed)
        self.mean = np.zeros(n_features, dtype=np.float32)
        self.scale = np.ones(n_features, dtype=np.float32)
        self.fitted = False

    def fit(self, features: np.ndarray, targets: np.ndarray, steps: int = 500) -> float:
        """Minibatch Adam steps on (features, targets in [0, 1]); returns the last loss."""
        features = np.asarray(features, dtype=np.float32)
        targets = np.asarray(targets, dtype=np.float32).reshape(-1)
        self.mean = features.mean(axis=0)
        self.scale = features.std(axis=0) + 1e-3
        x = torch.from_numpy((features - self.mean) / self.scale)
        y = torch.from_numpy(targets)
        loss = torch.zeros(())
        for _ in range(steps):
            batch = torch.from_numpy(self.rng.integers(0, len(x), size=min(256, len(x))))
            logits = self.net(x[batch]).squeeze(1)
            loss = nn.functional.binary_cross_entropy_with_logits(logits, y[batch])
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.optimizer.step()
        self.fitted = True
        return float(loss.detach())

    def probability(self, features: np.ndarray) -> np.ndarray:
        """The predicted probability per row (0.5 everywhere before the first fit)."""
        if not self.fitted:
            return np.full(len(features), 0.5)
        x = torch.from_numpy((np.asarray(features, dtype=np.float32) - self.mean) / self.scale)
        with torch.inference_mode():
            return torch.sigmoid(self.net(x).squeeze(1)).numpy().astype(np.float64)
