"""Logging a round's statistics under SB3's logger, in the reference's vocabulary.

Round metrics go under the trainer's prefix (``dagger/online_loss``, ``dagger/beta``, ...),
evaluation under ``eval/`` (``eval/mean_reward``, ``eval/<task metric>``), timings under
``time/`` and the training episodes' returns under ``rollout/`` (SB3's names, kept so that
TensorBoard dashboards built for SB3 read dagger-gym runs).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["TIME_KEYS", "log_round"]

TIME_KEYS = ("collect_time", "update_time", "eval_time")


def log_round(model: Any, stats: dict[str, float], log_interval: int) -> None:
    """Record ``stats`` in ``model.logger`` and dump every ``log_interval`` rounds.

    Args:
        model: The trainer (its ``logger``, ``log_prefix``, ``best_round``, ``ep_info_buffer``).
        stats: The round's statistics (``eval_*`` keys are evaluation results).
        log_interval: Rounds between dumps.
    """
    prefix = model.log_prefix
    for key, value in stats.items():
        if key.startswith("eval_") and key != "eval_time":
            model.logger.record(f"eval/{key[5:]}", value)
        elif key in TIME_KEYS:
            model.logger.record(f"time/{key}", value)
        elif key == "timesteps":
            model.logger.record("time/total_timesteps", value)
        else:
            model.logger.record(f"{prefix}/{key}", value)
    model.logger.record(f"{prefix}/best_round", model.best_round)
    if model.ep_info_buffer:
        episodes = model.ep_info_buffer
        model.logger.record("rollout/ep_rew_mean", float(np.mean([e["r"] for e in episodes])))
        model.logger.record("rollout/ep_len_mean", float(np.mean([e["l"] for e in episodes])))
    if stats.get("round", 0) % max(log_interval, 1) == 0:
        model.logger.dump(step=model.num_timesteps)
