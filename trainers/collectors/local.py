"""The local collector: runs the behaviour policy, labels every observation, tracks episodes.

One round's collection (steps 1-2 of Algorithm 4.1) is the same for every imitation trainer:
ask the trainer who acts (``act``), ask it which labelled observations it keeps (``record``,
which returns them), step the envs, label the returned observations with the expert (across
automatic resets: :class:`~dagger_gym.trainers.collectors.labels.ExpertLabeller`), and advance
the episode ids and step counters that the dataset stores with each row. The round comes back
as a :class:`~dagger_gym.trainers.loop.protocol.CollectedRound`; the round loop alone
appends its rows to D. A trainer that must cut an episode (forward training) calls
:meth:`RoundCollector.end_episode`; nothing else in the collector is a trainer's to change.

Two rules make a round independent of how its envs are spread over processes, so that a Ray
run (:mod:`dagger_gym.trainers.collectors.ray`) equals a local one: the random draws of env j
come from its own stream (:class:`~dagger_gym.trainers.collectors.draws.EnvDraws`), and its
episodes are numbered ``first_episode + k * total_envs + j`` (its k-th episode since the
collector started), not in the order episodes happen to end across envs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import (
    VecEnv,
    VecEnvWrapper,
    VecNormalize,
    VecTransposeImage,
)

from dagger_gym.experts import Expert
from dagger_gym.trainers.collectors.draws import EnvDraws
from dagger_gym.trainers.collectors.labels import ExpertLabeller
from dagger_gym.trainers.loop.protocol import (
    Act,
    CollectedRound,
    CollectedStep,
    Progress,
    Record,
    RoundRows,
)

__all__ = ["RoundCollector"]


class RoundCollector:
    """Collects rounds from a VecEnv, pairing each observation with the expert's label.

    Args:
        env: The training VecEnv.
        expert: The expert (checked against the env's action space by the trainer).
        first_episode: The id of the first episode (a resumed run continues its numbering).
        env_indices: The indices of ``env``'s envs in the whole training VecEnv (default
            ``0 .. num_envs - 1``; a Ray worker holds a slice of it).
        total_envs: Envs of the whole training VecEnv (default ``env.num_envs``).
        on_demand: Label nothing as the envs step: the trainer's hooks ask for the labels they
            need with :meth:`query` (robot-gated trainers). :attr:`labels` is then None.
    """

    evaluates_remotely = False
    """Evaluation runs in the trainer's process, on the trainer's own evaluation env."""

    def evaluate(self, evaluator: Any) -> None:
        """None: the trainer evaluates in its own process, on its own evaluation env."""
        return None

    def __init__(
        self,
        env: VecEnv,
        expert: Expert,
        first_episode: int = 0,
        env_indices: np.ndarray | None = None,
        total_envs: int | None = None,
        on_demand: bool = False,
    ) -> None:
        self.env = env
        self.labeller = ExpertLabeller(env, expert, on_demand)
        self.on_demand = on_demand
        self._started = False
        self.n_envs = env.num_envs
        self.env_indices = (
            np.arange(self.n_envs, dtype=np.int64)
            if env_indices is None
            else np.asarray(env_indices, dtype=np.int64)
        )
        self.total_envs = self.n_envs if total_envs is None else int(total_envs)
        self.first_episode = int(first_episode)
        self.episode_counts = np.full(self.n_envs, -1, dtype=np.int64)
        """Episodes each env has started since this collector started, minus one."""
        self.draws: EnvDraws = EnvDraws(0, 0, self.env_indices)
        """This round's random streams, one per env (:meth:`begin_round`)."""
        self.observations: Any = None
        """The observations the envs are at (the next step's input)."""
        self.labels: np.ndarray | None = None
        """The expert's labels of :attr:`observations` (None when labelling on demand)."""
        self.may_ask = np.ones(self.n_envs, dtype=bool)
        """The envs whose rows this step may keep: the round's last, partial step keeps the
        first envs only, and a spent label budget none (a gated trainer asks only these)."""
        self.queries = 0
        """Labels asked with :meth:`query` in the round in progress."""
        self.episode_ids = np.zeros(self.n_envs, dtype=np.int64)
        self.episode_steps = np.zeros(self.n_envs, dtype=np.int64)
        """Steps taken so far in each env's current episode."""
        self.episode_starts = np.ones(self.n_envs, dtype=bool)

    @property
    def started(self) -> bool:
        """Whether :meth:`start` has labelled the envs' current observations."""
        return self._started

    @property
    def next_episode(self) -> int:
        """An id above every id given so far (where a resumed run starts numbering)."""
        return self.first_episode + (int(self.episode_counts.max()) + 1) * self.total_envs

    def start(self, observations: Any, episode_counts: np.ndarray | None = None) -> None:
        """Label the first observations of freshly reset envs and start their episodes.

        Args:
            observations: The envs' observations after reset.
            episode_counts: Episodes each env had already started, minus one (a restarted
                Ray worker continues its envs' numbering); default: none.
        """
        self.observations = observations
        self.labels = self.labeller.after_reset(observations)
        self._started = True
        previous = (
            np.full(self.n_envs, -1, dtype=np.int64)
            if episode_counts is None
            else np.asarray(episode_counts, dtype=np.int64)
        )
        self.episode_counts = previous.copy()
        self.episode_ids = np.zeros(self.n_envs, dtype=np.int64)
        self.episode_steps = np.zeros(self.n_envs, dtype=np.int64)
        for index in range(self.n_envs):
            self._new_episode(index)
        self.episode_starts = np.ones(self.n_envs, dtype=bool)

    def begin_round(self, seed: int, round_number: int) -> None:
        """Draw this round's random streams (one per env: :class:`EnvDraws`)."""
        self.draws = EnvDraws(seed, round_number, self.env_indices)

    def query(self, mask: np.ndarray) -> np.ndarray:
        """Ask the expert for the labels of the envs ``mask`` selects, at :attr:`observations`.

        Only envs in :attr:`may_ask` may be asked (the others' rows could not be kept).

        Returns:
            One label per selected env, in env order.

        Raises:
            ValueError: If ``mask`` selects an env outside :attr:`may_ask`.
        """
        mask = np.asarray(mask, dtype=bool)
        if np.any(mask & ~self.may_ask):
            raise ValueError(
                f"Envs {np.flatnonzero(mask & ~self.may_ask).tolist()} may not be asked at "
                "this step (the round's last, partial step, or a spent label budget): ask "
                "only where collector.may_ask holds."
            )
        if not mask.any():
            return np.zeros((0,), dtype=np.float32)
        self.queries += int(mask.sum())
        return self.labeller.query(self.observations, np.flatnonzero(mask))

    def collect(
        self,
        n_steps: int,
        act: Act,
        record: Record,
        on_step: Callable[[CollectedStep], bool],
        progress: Progress | None = None,
        budget_left: Callable[[], int] | None = None,
        after_step: Callable[[], None] | None = None,
        labels_left: Callable[[int], int] | None = None,
    ) -> CollectedRound:
        """Collect until ``progress`` reaches ``n_steps`` (or ``on_step`` stops it).

        Every vectorised step labels all envs; on the step that completes the round only the
        first ``n_steps - taken`` envs' rows are offered to ``record`` (and counted), so that a
        round of ``n_steps`` env steps yields exactly ``n_steps`` samples with several envs.

        Args:
            n_steps: The round's size.
            act: Who acts (the trainer's behaviour policy).
            record: The rows a step keeps (the trainer's ``_record``); returned, not stored.
            on_step: Called after every vectorised step (SB3 callbacks); False stops.
            progress: The round's progress given the rows recorded and the env steps taken
                (default: those steps; forward training counts the rows it recorded).
            budget_left: Env steps left in ``learn``'s budget; collection stops once it is 0
                (for a ``progress`` that is not env steps).
            after_step: Called after each step's bookkeeping (forward training cuts episodes).
            labels_left: Labels the expert may still give, given the rows this round has
                kept (a label budget); the round ends once it is 0, and a step keeps the rows
                of at most that many envs.

        Returns:
            The round's rows (for the loop to aggregate) and counters.
        """
        if not self.started:
            raise RuntimeError("RoundCollector.start(observations) must be called first.")
        rows = RoundRows()
        counts = CollectedRound(rows=None, completed=True)
        taken = 0
        self.queries = 0
        while (taken if progress is None else progress(len(rows), taken)) < n_steps:
            if taken and budget_left is not None and budget_left() <= 0:
                break
            left = self.total_envs if labels_left is None else labels_left(len(rows))
            if left <= 0:
                counts.budget_spent = True
                break
            # The round's arithmetic is over all envs (a Ray worker holds a slice of them):
            # the last, partial step keeps the first envs of the whole VecEnv.
            total = self.total_envs
            counted = total if progress is not None else min(total, n_steps - taken)
            keep = self.env_indices < counted
            self.may_ask = keep & (self.env_indices < left)
            taken += counted
            if not self._step(act, record, keep, on_step, after_step, rows, counts):
                counts.completed = False
                break
        counts.rows = rows.merged()
        counts.expert_queries = self.queries
        self.may_ask = np.ones(self.n_envs, dtype=bool)
        return counts

    def _step(
        self,
        act: Act,
        record: Record,
        keep: np.ndarray,
        on_step: Callable[[CollectedStep], bool],
        after_step: Callable[[], None] | None,
        rows: RoundRows,
        counts: CollectedRound,
    ) -> bool:
        observations, labels = self.observations, self.labels
        actions, from_expert = act(observations, labels)
        rows.add(record(observations, labels, self.may_ask))
        new_observations, rewards, dones, infos = self.env.step(actions)
        counted = int(keep.sum())
        counts.steps_collected += counted
        counts.expert_actions_executed += int(np.sum(from_expert[keep]))
        self.labels = self.labeller.after_step(new_observations, infos, dones)
        self._advance_episodes(dones)
        self.observations = new_observations
        self.episode_starts = dones
        if after_step is not None:
            after_step()
        return on_step(CollectedStep(new_observations, rewards, dones, infos, counted))

    def close(self) -> None:
        """Nothing to release: the envs belong to the trainer."""

    def _advance_episodes(self, dones: np.ndarray) -> None:
        self.episode_steps += 1
        for index in np.flatnonzero(dones):
            self._new_episode(int(index))

    def _new_episode(self, index: int) -> None:
        self.episode_counts[index] += 1
        self.episode_ids[index] = (
            self.first_episode
            + self.episode_counts[index] * self.total_envs
            + self.env_indices[index]
        )
        self.episode_steps[index] = 0

    def end_episode(self, index: int) -> None:
        """End env ``index``'s episode now: reset it, label its new first observation.

        Forward training uses it to cut an episode once it has left the block being trained.
        The env must allow early resets (SB3's ``Monitor`` does by default).
        """
        observation, info = self.env.env_method("reset", indices=[index])[0]
        observation = _as_wrapped(self.env, observation)
        if isinstance(self.observations, dict):
            for key in self.observations:
                self.observations[key][index] = observation[key]
        else:
            self.observations[index] = observation
        assert self.labels is not None
        self.labels[index] = self.labeller.after_env_reset(index, observation, info)
        self.episode_starts[index] = True
        self._new_episode(index)


def _as_wrapped(env: VecEnv, observation: Any) -> Any:
    """A raw env's observation as the VecEnv wrappers around it would have returned it.

    ``env_method("reset")`` reaches the inner envs past SB3's VecEnv wrappers, so the image
    transpose that SB3 adds for image observations (``VecTransposeImage``) and
    ``VecNormalize``'s scaling must be applied here, innermost first.
    """
    chain = []
    while isinstance(env, VecEnvWrapper):
        chain.append(env)
        env = env.venv
    for wrapper in reversed(chain):
        if isinstance(wrapper, VecTransposeImage):
            observation = wrapper.transpose_observations(observation)
        elif isinstance(wrapper, VecNormalize):
            observation = wrapper.normalize_obs(observation)
    return observation
