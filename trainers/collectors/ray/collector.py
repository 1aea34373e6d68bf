"""The driver's side of Ray collection: workers, the round's broadcast, shards, faults.

:class:`RayCollector` has the interface of the local
:class:`~dagger_gym.trainers.collectors.local.RoundCollector` that the trainer base drives
(``start``, ``collect``, ``started``, ``next_episode``, the counters). A round:

1. the trainer's state for the round (its policy and weights, the round number, beta's
   schedule: :func:`~dagger_gym.trainers.collectors.ray.worker.trainer_state`) is put in Ray's
   object store once (``ray.put``) and every worker receives the same reference;
2. each worker collects its share (:meth:`CollectionWorker.collect`) and returns a shard;
3. the driver interleaves the shards by (step, env), the order a local VecEnv of all the envs
   records, and appends them to D in one call: a seeded Ray run's dataset equals a local run's
   with the same number of envs.

Faults (:mod:`~dagger_gym.trainers.collectors.ray.faults`). A worker whose process or node dies,
or whose shard takes longer than ``timeout``, is replaced by a new actor (its envs rebuilt and
reset, their episode numbering continued) and its shard collected again; nothing of a round
reaches D before every shard has arrived, so a retried shard can be neither lost nor counted
twice. After ``max_restarts`` replacements within one round, or a replacement that cannot start
within ``start_timeout`` (a node left and the cluster lacks its CPUs), the round fails with
:class:`CollectionFailed`, D and the last checkpoint as they were, and its workers stopped (so a
resume in the same process finds their CPUs free). A worker that raises (a bug, an expert's
error) is not retried: its traceback is raised in the driver.

A replaced worker's envs start new episodes from fresh resets (seeded from the env seed, the
env and how many times it was replaced), so from that round on the run is still exact in its
counts but no longer draw-for-draw the local run.
"""

from __future__ import annotations

import inspect
import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecTransposeImage

from dagger_gym.experts import Expert
from dagger_gym.naming import did_you_mean
from dagger_gym.trainers.collectors.env_copies import copy_factory
from dagger_gym.trainers.collectors.ray.cluster import (
    connect,
    cpu_arithmetic,
    import_ray,
    local_too_small,
    started_here,
)
from dagger_gym.trainers.collectors.ray.faults import CollectionFailed, RoundTasks
from dagger_gym.trainers.collectors.ray.shards import Shard, merge_shards
from dagger_gym.trainers.collectors.ray.worker import CollectionWorker
from dagger_gym.trainers.loop.evaluation import EvaluationEpisodes, RoundEvaluator
from dagger_gym.trainers.loop.protocol import CollectedRound, CollectedStep

__all__ = ["CollectionFailed", "RayCollector", "check_collector_kwargs"]

_RESEED = 1_000_003
"""Env seeds of a replaced worker: ``seed + j + replacements * _RESEED``."""


class RayCollector:
    """Collects rounds in Ray actors, each holding ``envs_per_worker`` of the training envs.

    Args:
        trainer: The trainer: its class (whose hooks the workers run), its
            ``replica_state()`` (what a worker's replica receives each round), its ``env`` (the
            task, rebuilt in the workers) and ``wrap_training_env``.
        expert: The expert, sent to every worker once.
        first_episode: The id of the first episode.
        num_workers: Ray actors.
        envs_per_worker: Envs in each actor (the run has ``num_workers * envs_per_worker``).
        address: A Ray cluster to attach to (``"auto"``: the one ``ray start`` runs on this
            machine; ``"ray://host:10001"``: a remote one; ``"host:port"``, which must answer).
            None: the Ray already initialised in this process, else the cluster ``ray start``
            recorded on this machine if its head still answers, else a new Ray on this machine
            alone (:func:`~dagger_gym.trainers.collectors.ray.cluster.connect`).
        max_restarts: Worker replacements allowed within one round before it fails.
        timeout: Seconds a shard may take before its worker is treated as lost and replaced
            (None: no limit); a replacement's start is bounded by ``start_timeout`` instead.
        num_cpus: CPUs each actor asks Ray for (1: one env process per core, as
            ``SubprocVecEnv``).
        start_timeout: Seconds the workers, and a replacement within a round, may take to
            start (Ray waits for CPUs that an autoscaler may add; a cluster without them fails
            here, with the CPU arithmetic; a Ray started here alone fails at once).
        seed: Env seed of env 0 (env j: ``seed + j``, as SB3 seeds a VecEnv), or None.
    """

    evaluates_remotely = True
    """The round's evaluation episodes run in the workers too (:meth:`evaluate`)."""

    def __init__(
        self,
        trainer: Any,
        expert: Expert,
        first_episode: int = 0,
        num_workers: int = 2,
        envs_per_worker: int = 1,
        address: str | None = None,
        max_restarts: int = 3,
        timeout: float | None = None,
        num_cpus: float = 1.0,
        start_timeout: float = 300.0,
        seed: int | None = None,
    ) -> None:
        self.ray = import_ray()
        if not self.ray.is_initialized():
            connect(self.ray, address)
        self.trainer = trainer
        self.expert = expert
        self.num_workers = int(num_workers)
        self.envs_per_worker = int(envs_per_worker)
        self.n_envs = self.num_workers * self.envs_per_worker
        self.first_episode = int(first_episode)
        self.max_restarts = int(max_restarts)
        self.timeout = timeout
        self.num_cpus = float(num_cpus)
        self.start_timeout = float(start_timeout)
        self.seed = seed
        self.simulated_steps = 0
        """Rollout steps the workers simulated (SEARN, AggreVaTe)."""
        self.driver_cpu_seconds = 0.0
        """CPU time the driver spent on the last round's collection (broadcast, waiting for,
        receiving and merging shards): what limits how many workers one driver can feed."""
        self.replacements = np.zeros(self.num_workers, dtype=np.int64)
        """How many times each worker has been replaced (over the run)."""
        self.episode_counts = np.full(self.n_envs, -1, dtype=np.int64)
        self._make_env = copy_factory(
            trainer.env, trainer.wrap_training_env, expert, 'collector="ray"'
        )
        self._transpose = _check_vec_wrappers(trainer.env)
        self._actor_class = self.ray.remote(num_cpus=num_cpus, max_restarts=0)(CollectionWorker)
        self.workers: list[Any] = []
        self._started = False
        self._round_number = 0

    # ------------------------------------------------------------------ the interface
    @property
    def started(self) -> bool:
        """Whether the workers exist (and have reset their envs)."""
        return self._started

    @property
    def next_episode(self) -> int:
        """An id above every episode id given so far."""
        return self.first_episode + (int(self.episode_counts.max()) + 1) * self.n_envs

    def env_indices(self, worker: int) -> list[int]:
        """The global indices of worker ``worker``'s envs."""
        return list(range(worker * self.envs_per_worker, (worker + 1) * self.envs_per_worker))

    def start(self, observations: Any = None) -> None:
        """Start the workers: each builds and resets its envs (the driver's stay unused).

        Raises:
            CollectionFailed: At once if this process started the Ray it runs on (no address:
                no autoscaler can add CPUs) and it has fewer CPUs than the workers need; else
                if the workers have not all started within ``start_timeout`` (the cluster lacks
                or other actors hold the CPUs they ask for, or their envs fail to build).
        """
        arithmetic, short, busy = cpu_arithmetic(self.ray, self.num_workers, self.num_cpus)
        if short and started_here(self.ray):
            raise CollectionFailed(local_too_small(self.ray, self.num_workers, self.num_cpus))
        fixes = (
            "lower num_workers, pass collector_kwargs={'num_cpus': ...} below 1, or add nodes "
            "(ray start --address ...)"
        )
        if short:
            warnings.warn(f"{arithmetic}: {fixes}; waiting for an autoscaler.", stacklevel=3)
        state = self.ray.put(self.trainer.replica_state())
        self.workers = [self._spawn(index, state) for index in range(self.num_workers)]
        try:
            pids = [worker.pid.remote() for worker in self.workers]
            self.ray.get(pids, timeout=self.start_timeout)
        except BaseException as error:
            self.close()
            if not isinstance(error, self.ray.exceptions.GetTimeoutError):
                raise
            if short:
                reason = f"{arithmetic}: {fixes}"
            elif busy:
                reason = (
                    f"{arithmetic}: other actors hold the rest (another run's workers?): stop "
                    f"them, or {fixes}"
                )
            else:
                reason = "their envs may not build there"
            raise CollectionFailed(
                f"The Ray workers did not start within {self.start_timeout:g} s: {reason}."
            ) from None
        self._started = True

    def begin_round(self, seed: int, round_number: int) -> None:
        """Remember the round's draws' seed (the workers draw them)."""
        self._round_seed = (int(seed), int(round_number))
        self._round_number = int(round_number)

    def collect(
        self,
        n_steps: int,
        act: Any,
        record: Any,
        on_step: Callable[[CollectedStep], bool],
        progress: Any = None,
        budget_left: Any = None,
        after_step: Any = None,
        labels_left: Callable[[int], int] | None = None,
    ) -> CollectedRound:
        """Collect a round of ``n_steps`` steps in the workers; returns its merged rows.

        ``act`` and ``record`` must be methods of the trainer: the workers run the same-named
        methods of their replicas. ``on_step`` is called once, for the whole round (SB3
        callbacks see one step of ``n_steps`` env steps). A label budget (``labels_left``)
        shortens the round to the labels left (the trainers Ray collects keep one row per
        env step).

        Raises:
            CollectionFailed: If a worker raised, or kept dying past ``max_restarts``.
        """
        if progress is not None:  # the constructor refused such trainers already
            raise ValueError(
                'collector="ray" collects rounds of a fixed number of steps; this trainer ends '
                "its rounds or episodes as it goes (forward training, HG-DAgger, "
                'round_ends="episode"): use the local collector.'
            )
        if labels_left is not None:
            n_steps = min(n_steps, labels_left(0))
            if n_steps <= 0:
                return CollectedRound(rows=None, completed=True, budget_spent=True)
        hooks = (_method_name(act, self.trainer), _method_name(record, self.trainer))
        seed, round_number = self._round_seed
        cpu = time.process_time()
        state = self.ray.put(self.trainer.replica_state())
        shards = self._collect_shards(state, round_number, n_steps, seed, hooks)
        collected = self._merge(shards)
        self.driver_cpu_seconds = time.process_time() - cpu
        infos = [{"episode": info} for shard in shards for info in shard.episode_infos]
        dones = np.ones(len(infos), dtype=bool)
        step = CollectedStep(None, np.zeros(len(infos)), dones, infos, collected.steps_collected)
        collected.completed = on_step(step)
        return collected

    def end_episode(self, index: int) -> None:
        """Not available: episodes run in the workers."""
        raise NotImplementedError('collector="ray" cannot end an env\'s episode from the driver.')

    def close(self) -> None:
        """Stop the workers (their processes end; the Ray runtime stays up)."""
        for worker in self.workers:
            self.ray.kill(worker)
        self.workers = []
        self._started = False

    # ------------------------------------------------------------------ workers and faults
    def _spawn(self, index: int, state: Any) -> Any:
        env_indices = self.env_indices(index)
        seed = None
        if self.seed is not None:
            seed = self.seed + int(self.replacements[index]) * _RESEED
        counts = self.episode_counts[env_indices]
        counts = None if (counts < 0).all() else counts
        return self._actor_class.options(scheduling_strategy="SPREAD").remote(
            type(self.trainer),
            state,
            self._make_env,
            self.expert,
            env_indices,
            self.n_envs,
            self.first_episode,
            counts,
            seed,
            self._transpose,
        )

    def _collect_shards(
        self, state: Any, round_number: int, n_steps: int, seed: int, hooks: tuple[str, str]
    ) -> list[Shard]:
        def task(worker: Any, index: int) -> Any:
            return worker.collect.remote(state, round_number, n_steps, seed, hooks)

        tasks = dict.fromkeys(range(self.num_workers), task)
        shards = RoundTasks(self, state, round_number, tasks, "collected").run()  # faults: .faults
        return [shards[index] for index in range(self.num_workers)]

    def evaluate(self, evaluator: RoundEvaluator) -> dict[str, float] | None:
        """The round's evaluation, its episodes split in blocks over the workers.

        Episode k is reset with ``seed + k`` wherever it runs, so the scores are the driver's
        (for a mixture policy, whose draws depend on how episodes are batched, the same in
        distribution). Returns None where the evaluation must stay in the driver: an
        evaluation env given as an object, or ``n_eval_episodes="all"``.
        """
        if evaluator.n_episodes == "all" or not (
            evaluator.source is None or isinstance(evaluator.source, str)
        ):
            return None
        blocks = np.array_split(np.arange(int(evaluator.n_episodes)), self.num_workers)
        state = self.ray.put(self.trainer.replica_state())

        def task_for(block: np.ndarray) -> Callable[[Any, int], Any]:
            def task(worker: Any, index: int) -> Any:
                return worker.evaluate.remote(
                    state,
                    evaluator.source,
                    evaluator.env_kwargs,
                    int(block[0]),
                    len(block),
                    evaluator.seed,
                )

            return task

        tasks = {index: task_for(block) for index, block in enumerate(blocks) if len(block)}
        results = RoundTasks(self, state, self._round_number, tasks, "evaluated").run()
        episodes = EvaluationEpisodes()
        for index in sorted(results):
            episodes.extend(results[index])
        return episodes.summary()

    def _merge(self, shards: list[Shard]) -> CollectedRound:
        """The round's rows and counters; keeps the envs' episode counts for restarts."""
        collected = CollectedRound(rows=merge_shards(shards), completed=True)
        for index, shard in enumerate(shards):
            collected.steps_collected += shard.steps_collected
            collected.expert_actions_executed += shard.expert_actions_executed
            collected.simulated_steps += shard.simulated_steps
            self.episode_counts[self.env_indices(index)] = shard.episode_counts
        self.simulated_steps += collected.simulated_steps
        return collected


_TRAINER_ARGUMENTS = {
    "num_workers": "num_workers",
    "envs_per_worker": "envs_per_worker",
    "address": "ray_address",
    "seed": "seed",
}
""":class:`RayCollector` arguments the trainer passes itself, and the trainer's name for them."""


def collector_kwargs_keys() -> list[str]:
    """The keys ``collector_kwargs`` may hold: :class:`RayCollector`'s own arguments."""
    parameters = list(inspect.signature(RayCollector.__init__).parameters)
    internal = {"self", "trainer", "expert", "first_episode", *_TRAINER_ARGUMENTS}
    return sorted(name for name in parameters if name not in internal)


def check_collector_kwargs(kwargs: dict[str, Any] | None) -> None:
    """Refuse keys of a trainer's ``collector_kwargs`` that :class:`RayCollector` does not take.

    Called where the trainer is built, so that a typo fails there rather than at ``learn``.

    Raises:
        ValueError: One line naming the first bad key, the close match ("did you mean ...?")
            or the trainer's own argument it belongs to, and the valid keys.
    """
    valid = collector_kwargs_keys()
    for key in kwargs or {}:
        if key in valid:
            continue
        if key in _TRAINER_ARGUMENTS:
            hint = f" Pass {_TRAINER_ARGUMENTS[key]}= to the trainer itself, not here."
        else:
            hint = did_you_mean(key, valid)
        raise ValueError(
            f"collector_kwargs has an unknown key {key!r}.{hint} The valid keys: "
            f"{', '.join(valid)}."
        )


def _method_name(method: Any, trainer: Any) -> str:
    """The name of a method of ``trainer`` (what a worker's replica runs under that name)."""
    name = getattr(method, "__name__", None)
    if getattr(method, "__self__", None) is not trainer or name is None:
        raise ValueError(
            'collector="ray" runs the trainer\'s own methods in its workers; it was given '
            f"{method!r}, which is not a method of the trainer."
        )
    return name


def _check_vec_wrappers(env: VecEnv) -> bool:
    """Whether the driver's VecEnv transposes images; refuse wrappers a worker cannot copy."""
    transpose = False
    while isinstance(env, VecEnvWrapper):
        if isinstance(env, VecTransposeImage):
            transpose = True
        else:
            raise ValueError(
                f'collector="ray" builds the envs in its workers and cannot copy the '
                f"{type(env).__name__} around the training VecEnv (its state lives in the "
                "driver): pass the env id, or a VecEnv without VecEnv wrappers."
            )
        env = env.venv
    return transpose
