"""A small neural dynamics model trained by the library's own online learners (reference §4.3).

The MLP predicts the state change x' - x from [x, u] (inputs and outputs normalised by running
moments of the data). Its transitions are stored in an
:class:`~dagger_gym.data.AggregatedDataset` (z = [x, u] as the observation, x' - x as the
label) and every round is handed to an :class:`~dagger_gym.learners.OnlineLearner` (by default
:class:`~dagger_gym.learners.WarmStartFTL`: a fixed number of minibatch steps on all of D, so a
round costs the same however much data there is) with a squared-error loss: the same no-regret
machinery that trains the imitation policies. The controllers linearise it about the target
(autograd Jacobians), so that it plugs into the same LQR solvers as the linear models.
"""

from __future__ import annotations

import json
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from dagger_gym.data import AggregatedDataset
from dagger_gym.learners import OnlineLearner, make_learner
from dagger_gym.policies.networks import tanh_mlp
from dagger_gym.sysid.models import DynamicsModel, Linearization, _transitions

__all__ = ["NeuralModel"]


class _ResidualMLP(nn.Module):
    """MLP on normalised [x, u] predicting the normalised x' - x."""

    def __init__(self, n_inputs: int, n_outputs: int, hidden: tuple[int, ...]) -> None:
        super().__init__()
        self.net = tanh_mlp(n_inputs, n_outputs, hidden)
        self.register_buffer("in_mean", torch.zeros(n_inputs))
        self.register_buffer("in_std", torch.ones(n_inputs))
        self.register_buffer("out_mean", torch.zeros(n_outputs))
        self.register_buffer("out_std", torch.ones(n_outputs))

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return self.net((z - self.in_mean) / self.in_std)

    def residual(self, z: torch.Tensor) -> torch.Tensor:
        """X' - x in the data's units."""
        return self.forward(z) * self.out_std + self.out_mean


def _squared_error(module: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
    """Per-sample squared error in normalised units (every state dimension weighs the same)."""
    assert isinstance(module, _ResidualMLP)
    z = batch["obs"].to(torch.float32)
    target = (batch["actions"] - module.out_mean) / module.out_std
    return ((module(z) - target) ** 2).sum(dim=1)


class NeuralModel(DynamicsModel):
    """x_{t+1} = x_t + MLP(x_t, u_t), trained online by a dagger-gym learner.

    Args:
        state_dim: n.
        control_dim: m.
        hidden: Hidden layer sizes.
        learner: An :class:`~dagger_gym.learners.OnlineLearner` or its name (default
            ``"warm_ftl"``).
        learner_kwargs: Its constructor arguments (default ``gradient_steps=500``).
        learning_rate: Adam's step size.
        seed: Seed of the weights and minibatches.
    """

    def __init__(
        self,
        state_dim: int,
        control_dim: int,
        hidden: tuple[int, ...] | list[int] = (64, 64),
        learner: OnlineLearner | str | None = None,
        learner_kwargs: dict[str, Any] | None = None,
        learning_rate: float = 1e-3,
        seed: int | None = 0,
    ) -> None:
        super().__init__(state_dim, control_dim)
        self.hidden = tuple(int(h) for h in hidden)
        if any(h < 1 for h in self.hidden):
            raise ValueError(f"hidden layer sizes must be positive, got {hidden!r}.")
        self.learning_rate = float(learning_rate)
        self.seed = seed
        n_inputs = self.state_dim + self.control_dim
        with torch.random.fork_rng():  # seeded weights without touching the global generator
            if seed is not None:
                torch.manual_seed(seed)
            self.module = _ResidualMLP(n_inputs, self.state_dim, self.hidden)
        self.optimizer = torch.optim.Adam(self.module.parameters(), lr=self.learning_rate)
        kwargs = {"gradient_steps": 500} if learner is None else {}
        kwargs.update(learner_kwargs or {})
        # What the file keeps of the learner: its name and arguments (an object is not saved).
        self._learner_settings = {
            "learner": learner if isinstance(learner, str) else None,
            "learner_kwargs": kwargs,
        }
        self.learner = make_learner(learner, **kwargs)
        self.learner.setup(self.module, self.optimizer, "cpu", seed=seed, loss_fn=_squared_error)
        self.dataset = AggregatedDataset(
            gym.spaces.Box(-np.inf, np.inf, (n_inputs,), np.float32),
            gym.spaces.Box(-np.inf, np.inf, (self.state_dim,), np.float32),
        )
        self._round = 0
        self._moments = np.zeros((3, n_inputs + self.state_dim))  # count, sum, sum of squares

    def update(self, x: Any, u: Any, x_next: Any, t: Any = None) -> None:
        """Aggregate the transitions and let the learner take its round."""
        x, u, x_next = _transitions(self, x, u, x_next)
        if len(x) == 0:
            return
        self._round += 1
        z = np.hstack([x, u])
        residual = np.asarray(x_next) - x
        steps = np.zeros(len(x)) if t is None else np.broadcast_to(np.asarray(t), (len(x),))
        self.dataset.extend(
            z.astype(np.float32),
            residual.astype(np.float32),
            round_number=self._round,
            episodes=np.zeros(len(x)),
            steps=steps,
        )
        self._update_normalisation(np.hstack([z, residual]))
        start = self.dataset.round_indices(self._round)
        self.learner.update(self.dataset, start, self._round)
        self.n_transitions += len(x)

    def _update_normalisation(self, rows: np.ndarray) -> None:
        # Running moments: the same normaliser for all of D after this round, at O(round) cost.
        self._moments += np.stack(
            [np.full(rows.shape[1], len(rows)), rows.sum(0), (rows**2).sum(0)]
        )
        count, total, squares = self._moments
        mean = total / count
        std = np.sqrt(np.maximum(squares / count - mean**2, 0.0)) + 1e-6
        n_in = self.state_dim + self.control_dim
        with torch.no_grad():
            self.module.in_mean.copy_(torch.as_tensor(mean[:n_in]))
            self.module.in_std.copy_(torch.as_tensor(std[:n_in]))
            self.module.out_mean.copy_(torch.as_tensor(mean[n_in:]))
            self.module.out_std.copy_(torch.as_tensor(std[n_in:]))

    def predict(self, x: Any, u: Any, t: Any = None) -> np.ndarray:
        """X + MLP(x, u) per row."""
        single = np.ndim(x) == 1
        x, u, _ = _transitions(self, x, u)
        with torch.no_grad():
            z = torch.as_tensor(np.hstack([x, u]), dtype=torch.float32)
            out = x + self.module.residual(z).double().numpy()
        return out[0] if single else out

    def linearize(
        self, t: int = 0, x: np.ndarray | None = None, u: np.ndarray | None = None
    ) -> Linearization:
        """(A, B, c) of the first-order expansion about (x, u): f(y, v) ~ A y + B v + c."""
        if x is None or u is None:
            raise ValueError("NeuralModel.linearize needs the point (x, u) to expand about.")
        n = self.state_dim
        z0 = torch.as_tensor(np.hstack([x, u]), dtype=torch.float32)
        jac = torch.autograd.functional.jacobian(self.module.residual, z0).double().numpy()
        A = np.eye(n) + jac[:, :n]
        B = jac[:, n:]
        f0 = self.predict(np.asarray(x, dtype=np.float64), np.asarray(u, dtype=np.float64))
        c = f0 - A @ np.asarray(x, dtype=np.float64) - B @ np.asarray(u, dtype=np.float64)
        return A, B, c

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Sizes, settings, the weights and the training data D (the optimizer is not saved).

        The model is Follow-the-Leader on all of its data, so the data are part of it: a loaded
        model's next round trains on every transition it had, as the uninterrupted run would.
        """
        settings = {
            "learning_rate": self.learning_rate,
            "seed": self.seed,
            **self._learner_settings,
        }
        arrays = {
            "sizes": np.array([self.state_dim, self.control_dim, self.n_transitions]),
            "hidden": np.array(self.hidden, dtype=np.int64),
            "moments": self._moments,
            "settings": np.array(json.dumps(settings)),
            "data.inputs": self.dataset.observations,
            "data.residuals": self.dataset.actions,
            "data.rounds": self.dataset.rounds,
            "data.steps": self.dataset.steps,
        }
        for name, value in self.module.state_dict().items():
            arrays[f"param.{name}"] = value.double().numpy()
        return arrays

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> NeuralModel:
        """The model of :meth:`to_arrays`, with its data (files without data: none).

        A file of dagger-gym 0.1.0 holds no data: the model predicts as saved, and its next
        round trains on the new transitions only.
        """
        n, m, count = (int(v) for v in arrays["sizes"])
        settings = json.loads(str(arrays["settings"])) if "settings" in arrays else {}
        model = cls(n, m, tuple(int(h) for h in arrays["hidden"]), **settings)
        state = {
            key[len("param.") :]: torch.as_tensor(value, dtype=torch.float32)
            for key, value in arrays.items()
            if key.startswith("param.")
        }
        model.module.load_state_dict(state)
        model._moments = np.array(arrays["moments"])
        model.n_transitions = count
        if "data.rounds" in arrays:
            rounds = np.asarray(arrays["data.rounds"], dtype=np.int64)
            for number in np.unique(rounds):
                rows = rounds == number
                model.dataset.extend(
                    np.asarray(arrays["data.inputs"])[rows],
                    np.asarray(arrays["data.residuals"])[rows],
                    round_number=int(number),
                    episodes=np.zeros(int(rows.sum())),
                    steps=np.asarray(arrays["data.steps"])[rows],
                )
            model._round = int(rounds.max()) if len(rounds) else 0
        return model
