"""A round's tasks on the Ray workers: the workers that die are replaced, slow shards time out.

:class:`RoundTasks` runs one task per worker (a shard of the round, or a block of evaluation
episodes) and waits for them all. A worker whose process or node dies, or whose task takes
longer than the collector's ``timeout``, is replaced by a new actor and its task run again; the
replacement's start is bounded by ``start_timeout``, not by ``timeout`` (its envs are rebuilt
first). After ``max_restarts`` replacements the round fails with :class:`CollectionFailed`,
saying what happened (workers died, or shards timed out) and what to change; a replacement that
cannot start (a node left and the cluster lacks its CPUs) fails within ``start_timeout`` with
the CPU arithmetic. Whatever way a round fails, the collector's workers are stopped first
(:meth:`~dagger_gym.trainers.collectors.ray.collector.RayCollector.close`), so that their CPUs
are free for a resume in the same process.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from dagger_gym.trainers.collectors.ray.cluster import RayCollectorError, cpu_arithmetic

__all__ = ["CollectionFailed", "RoundTasks"]


class CollectionFailed(RayCollectorError):
    """A round could not be collected: a worker kept dying, timed out or raised."""


def _times(count: int) -> str:
    return f"{count} time" + ("" if count == 1 else "s")


class RoundTasks:
    """One task per worker, run until each has returned (see the module).

    Args:
        collector: The :class:`~dagger_gym.trainers.collectors.ray.collector.RayCollector`
            (its ``workers``, ``_spawn``, ``timeout``, ``start_timeout``, ``max_restarts``).
        state: The round's broadcast trainer state (a replacement is built with it).
        round_number: The round (for the messages).
        tasks: ``tasks[i](worker, i)`` submits worker i's task and returns its reference.
        what: ``"collected"`` or ``"evaluated"`` (for the messages).
    """

    def __init__(
        self,
        collector: Any,
        state: Any,
        round_number: int,
        tasks: dict[int, Callable[[Any, int], Any]],
        what: str = "collected",
    ) -> None:
        self.collector = collector
        self.ray = collector.ray
        self.state = state
        self.round_number = round_number
        self.tasks = tasks
        self.what = what
        self.running: dict[Any, tuple[int, float | None]] = {}
        """A task's reference: its worker and the time by which it must have returned."""
        self.starting: dict[Any, tuple[int, float]] = {}
        """A replacement's first call: its worker and the time by which it must have started."""
        self.results: dict[int, Any] = {}
        self.died = 0
        self.timed_out = 0

    def run(self) -> dict[int, Any]:
        """Each worker's result; the collector's workers are stopped if the round fails.

        Raises:
            CollectionFailed: If a worker raised, kept being lost past ``max_restarts``, or a
                replacement did not start within ``start_timeout``.
        """
        try:
            for index in self.tasks:
                self._submit(index)
            while self.running or self.starting:
                lost = [loss for ref in self._wait() for loss in self._receive(ref)]
                for index, why in lost + self._expired():
                    self._replace(index, why)
        except BaseException:
            self.collector.close()  # free their CPUs: a resume in this process can start
            raise
        return self.results

    # ------------------------------------------------------------------ the steps
    def _submit(self, index: int) -> None:
        timeout = self.collector.timeout
        deadline = None if timeout is None else time.monotonic() + float(timeout)
        reference = self.tasks[index](self.collector.workers[index], index)
        self.running[reference] = (index, deadline)

    def _wait(self) -> list[Any]:
        deadlines = [deadline for _, deadline in self.running.values() if deadline is not None]
        deadlines += [deadline for _, deadline in self.starting.values()]
        left = max(min(deadlines) - time.monotonic(), 0.0) if deadlines else None
        ready, _ = self.ray.wait([*self.running, *self.starting], num_returns=1, timeout=left)
        return ready

    def _receive(self, reference: Any) -> list[tuple[int, str]]:
        """Take a finished call; the worker it lost (if it did), and how."""
        ray = self.ray
        lost = (ray.exceptions.RayActorError, ray.exceptions.GetTimeoutError)
        if reference in self.starting:
            index, _ = self.starting.pop(reference)
            try:
                ray.get(reference, timeout=0)
            except lost:
                return [(index, "died")]
            self._submit(index)
            return []
        index, _ = self.running.pop(reference)
        try:
            self.results[index] = ray.get(reference, timeout=0)
            return []
        except ray.exceptions.RayTaskError as error:
            if not _worker_lost(ray, error):
                raise CollectionFailed(
                    f"Round {self.round_number}: worker {index} (envs "
                    f"{self.collector.env_indices(index)}) raised; its traceback:\n{error}"
                ) from None
        except lost:
            pass
        return [(index, "died")]

    def _expired(self) -> list[tuple[int, str]]:
        """The workers whose task is late (stopped); fails if a replacement is late."""
        now = time.monotonic()
        for index, deadline in self.starting.values():
            if deadline <= now:
                raise CollectionFailed(self._not_started(index))
        late = [
            (reference, index)
            for reference, (index, deadline) in self.running.items()
            if deadline is not None and deadline <= now
        ]
        for reference, index in late:
            del self.running[reference]
            self.ray.kill(self.collector.workers[index])
        return [(index, "timed out") for _, index in late]

    def _replace(self, index: int, why: str) -> None:
        collector = self.collector
        if why == "died":
            self.died += 1
        else:
            self.timed_out += 1
        if self.died + self.timed_out > collector.max_restarts:
            raise CollectionFailed(self._gave_up())
        collector.replacements[index] += 1
        collector.workers[index] = collector._spawn(index, self.state)
        started = collector.workers[index].pid.remote()
        self.starting[started] = (index, time.monotonic() + collector.start_timeout)

    # ------------------------------------------------------------------ the messages
    def _kept(self) -> str:
        if self.what == "collected":
            return (
                "Nothing of this round was added to the dataset and the checkpoint of the last "
                "complete round is intact"
            )
        return "The checkpoint of the last complete round is intact"

    def _gave_up(self) -> str:
        collector = self.collector
        lost = []
        if self.died:
            lost.append(f"workers died {_times(self.died)}")
        if self.timed_out:
            lost.append(
                f"shards timed out {_times(self.timed_out)} (a shard took longer than "
                f"collector_kwargs['timeout']={collector.timeout:g} s)"
            )
        if self.died:
            fix = "check the cluster's nodes, then resume the run (or raise "
            fix += "collector_kwargs['max_restarts'])"
        else:
            fix = (
                "raise collector_kwargs['timeout'] above the time a worker's shard takes (None: "
                "no limit), then resume the run"
            )
        return (
            f"Round {self.round_number} could not be {self.what}: {' and '.join(lost)} "
            f"(max_restarts={collector.max_restarts}). {self._kept()}: {fix}."
        )

    def _not_started(self, index: int) -> str:
        collector = self.collector
        arithmetic, short, busy = cpu_arithmetic(
            self.ray, collector.num_workers, collector.num_cpus
        )
        if short:
            reason = (
                f"{arithmetic}: a node left. Add nodes (ray start --address ...), or resume with "
                "fewer num_workers or collector_kwargs={'num_cpus': ...} below 1"
            )
        elif busy:
            reason = f"{arithmetic}: other actors hold the CPUs it needs"
        else:
            reason = f"{arithmetic}: its envs may not build there"
        return (
            f"Round {self.round_number} could not be {self.what}: worker {index} was lost and "
            f"its replacement did not start within start_timeout={collector.start_timeout:g} s: "
            f"{reason}. {self._kept()}."
        )


def _worker_lost(ray: Any, error: Exception) -> bool:
    """Whether a task error means the worker's process or node went away (not a bug)."""
    cause = getattr(error, "cause", None)
    return isinstance(cause, ray.exceptions.RayActorError | ray.exceptions.WorkerCrashedError)
