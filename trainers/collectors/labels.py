"""Pairing every observation the trainer acts on with the expert's label (docs/architecture.md).

Labels come from :class:`~dagger_gym.wrappers.QueryExpert` inside the envs when every env of the
VecEnv is wrapped (computed in the workers, in parallel under ``SubprocVecEnv``); the label of a
new episode's first observation is then in the base VecEnv's ``reset_infos``. Otherwise they are
computed here: observation experts on the batch, privileged experts through
``VecEnv.env_method("expert_action")`` (the env's state is the returned observation's, the
automatic reset included).

Every batch of labels is checked here, in the main process, against the action space (one
vectorised :meth:`~dagger_gym.experts.Expert.check_labels` per VecEnv step), and an expert that
failed inside a worker (``QueryExpert(defer_errors=True)`` reports it in
``info["expert_error"]``) is raised as an :class:`~dagger_gym.experts.ExpertError` carrying the
worker's traceback and the env's index.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from dagger_gym.experts import Expert, ExpertError
from dagger_gym.info_keys import EXPERT_ACTION_KEY, EXPERT_ERROR_KEY
from dagger_gym.wrappers import QueryExpert, expert_action_from

__all__ = ["ExpertLabeller"]


class ExpertLabeller:
    """The expert's labels for the observations a VecEnv returns.

    With ``on_demand``, nothing is labelled as the envs step (:meth:`after_reset` and
    :meth:`after_step` return None): the trainer asks for the labels of some envs with
    :meth:`query` (robot-gated trainers, where their gate fires).

    Args:
        env: The training VecEnv.
        expert: The expert (checked against the env's action space by the trainer).
        on_demand: Label only when asked (:meth:`query`).

    Attributes:
        vec_step: VecEnv steps labelled since this labeller was built (0: the first reset);
            error messages name it.
    """

    def __init__(self, env: VecEnv, expert: Expert, on_demand: bool = False) -> None:
        self.env = env
        self.expert = expert
        self.on_demand = on_demand
        self.in_env = all(env.env_is_wrapped(QueryExpert))
        """Whether the envs label themselves (QueryExpert) or this object labels."""
        if on_demand and self.in_env and not all(env.get_attr("on_demand")):
            raise ValueError(
                "The envs label every step (QueryExpert without on_demand=True), but this "
                "trainer asks the expert only where its gate fires: wrap them with the "
                "trainer's wrap_training_env, or in QueryExpert(env, expert, on_demand=True)."
            )
        self.vec_step = 0

    def query(self, obs: Any, indices: np.ndarray) -> np.ndarray:
        """Ask the expert for the labels of the envs ``indices`` at their observations ``obs``.

        Args:
            obs: The envs' current observations (the whole batch).
            indices: The envs to label.

        Returns:
            One label per index, checked against the action space.
        """
        rows = [int(i) for i in indices]
        if self.in_env:
            infos = self.env.env_method("query_expert", indices=rows)
            labels = [
                self._from_info(info, i, "a query") for i, info in zip(rows, infos, strict=True)
            ]
            return self._checked(labels, rows)
        mask = np.zeros(self.env.num_envs, dtype=bool)
        mask[rows] = True
        picked = {k: v[mask] for k, v in obs.items()} if isinstance(obs, dict) else obs[mask]
        return self.label(picked, np.asarray(rows))

    def after_reset(self, obs: Any) -> np.ndarray | None:
        """Labels of the observations ``VecEnv.reset()`` returned (None: on demand)."""
        if self.on_demand:
            return None
        indices = range(self.env.num_envs)
        if self.in_env:
            infos = self._reset_infos()
            labels = [self._from_info(infos[i], i, "its reset") for i in indices]
            return self._checked(labels, indices)
        return self.label(obs, np.arange(self.env.num_envs))

    def after_step(
        self, obs: Any, infos: list[dict[str, Any]], dones: np.ndarray
    ) -> np.ndarray | None:
        """Labels of the observations ``VecEnv.step()`` returned, across automatic resets."""
        self.vec_step += 1
        if self.on_demand:
            return None
        if not self.in_env:
            return self.label(obs, np.arange(self.env.num_envs))
        reset_infos = self._reset_infos() if np.any(dones) else []
        labels = []
        for i, info in enumerate(infos):
            if dones[i]:
                if EXPERT_ERROR_KEY in info:  # labelling the terminal observation failed
                    expert_action_from(info, self._where(i, "the step that ended its episode"))
                labels.append(self._from_info(reset_infos[i], i, "its automatic reset"))
            else:
                labels.append(self._from_info(info, i, "its step"))
        return self._checked(labels, range(len(infos)))

    def after_env_reset(self, index: int, obs: Any, info: dict[str, Any]) -> Any:
        """The label of one env reset by hand (``env_method("reset")``) with its returned obs."""
        if self.on_demand:
            return None
        if self.in_env:
            label = self._from_info(info, index, "a reset by the trainer")
            return self._checked([label], [index])[0]
        batch = {k: v[None] for k, v in obs.items()} if isinstance(obs, dict) else obs[None]
        return self.label(batch, np.array([index]))[0]

    def label(self, obs: Any, indices: np.ndarray) -> np.ndarray:
        """Label here: observation experts on the batch, privileged ones via the envs."""
        rows = [int(i) for i in indices]
        if self.expert.privileged:
            try:
                actions = self.env.env_method("expert_action", indices=rows)
            except (EOFError, BrokenPipeError, ConnectionResetError) as error:
                # SubprocVecEnv: the env's expert_action() raised and took its worker with it.
                raise ExpertError(
                    f"A VecEnv worker died while {self.expert!r} computed expert_action() for "
                    f"envs {rows} ({type(error).__name__}). To see the expert's own traceback, "
                    "wrap each env in QueryExpert(env, expert, defer_errors=True), e.g. "
                    "make_vec_env(..., wrapper_class=DAgger.wrap_training_env, "
                    "wrapper_kwargs={'expert': expert})."
                ) from error
            return self._checked(actions, rows)
        return self.expert.label_batch(obs, where=self._row_place(rows))

    def _from_info(self, info: dict[str, Any], index: int, moment: str) -> Any:
        if EXPERT_ERROR_KEY in info or EXPERT_ACTION_KEY not in info:
            expert_action_from(info, self._where(index, moment))  # raises
        return info[EXPERT_ACTION_KEY]

    def _where(self, index: int, moment: str = "") -> str:
        after = f", after {moment}" if moment else ""
        return f"env {index} of the VecEnv at VecEnv step {self.vec_step}{after}"

    def _row_place(self, rows: Sequence[int]) -> Any:
        def place(row: int | None) -> str:
            if row is None:
                return f"for the batch of {len(rows)} envs at VecEnv step {self.vec_step}"
            return f"for {self._where(rows[row])}"

        return place

    def _checked(self, labels: Sequence[Any], rows: Sequence[int]) -> np.ndarray:
        """The labels stacked into one batch and checked against the action space."""
        try:
            batch = np.stack([np.asarray(label) for label in labels])
        except ValueError:
            shapes = ", ".join(
                f"env {i}: {np.shape(label)}" for i, label in zip(rows, labels, strict=True)
            )
            raise ExpertError(
                f"{self.expert!r} returned labels of different shapes at VecEnv step "
                f"{self.vec_step} ({shapes}); an expert must return one action of "
                f"{self.expert.action_space} per observation."
            ) from None
        return self.expert.check_labels(batch, len(labels), where=self._row_place(rows))

    def _reset_infos(self) -> list[dict[str, Any]]:
        """The infos of the last automatic resets, from the innermost VecEnv.

        VecEnv wrappers (``VecTransposeImage``, ``VecNormalize``) keep a ``reset_infos`` of their
        own that their ``step`` does not fill; the base VecEnv's is the real one.
        """
        venv = self.env
        while isinstance(venv, VecEnvWrapper):
            venv = venv.venv
        return venv.reset_infos
