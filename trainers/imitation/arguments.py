"""Checks of the trainers' constructor arguments, run before any env is built or step taken.

Every argument a user can get wrong is checked here with a message that names the problem and
the fix; old argument names still work with a ``DeprecationWarning``.
"""

from __future__ import annotations

import inspect
import warnings
from typing import Any

import gymnasium as gym
import numpy as np

from dagger_gym.naming import did_you_mean
from dagger_gym.trainers.imitation.accounting import LabelBudget

__all__ = [
    "RENAMED",
    "check_collector",
    "check_eval_episodes",
    "check_n_envs",
    "check_round_ends",
    "check_round_size",
    "policy_from_name",
    "refuse_hedge",
    "renamed_arguments",
    "round_only_defaults",
]

RENAMED = {"rollout_steps": "steps_per_round", "deterministic_rollouts": "deterministic_collection"}
"""Old argument names still accepted: "rollout" now means only a cost-to-go simulation
(SEARN, AggreVaTe), never the round's collection."""


def renamed_arguments(trainer: type, renamed: dict[str, Any]) -> dict[str, Any]:
    """Map old argument names to the new ones (warning), refuse unknown ones (closest named).

    Raises:
        TypeError: For an argument the trainer does not take.
    """
    mapped = {}
    for old, value in renamed.items():
        if old not in RENAMED:
            raise TypeError(
                f"{trainer.__name__} got an unexpected argument {old!r}."
                f"{did_you_mean(old, argument_names(trainer))}"
            )
        warnings.warn(f"{old!r} is now called {RENAMED[old]!r}.", DeprecationWarning, stacklevel=3)
        mapped[RENAMED[old]] = value
    return mapped


def argument_names(trainer: type) -> list[str]:
    """The constructor arguments of ``trainer`` and of the trainer bases it passes kwargs to."""
    names: set[str] = set()
    for klass in trainer.__mro__:
        if "__init__" in vars(klass) and klass.__module__.startswith("dagger_gym"):
            names |= set(inspect.signature(klass.__init__).parameters)
    return sorted(names - {"self", "kwargs", "renamed", "_init_setup_model"})


def policy_from_name(trainer: type, aliases: dict[str, type], name: str) -> type:
    """The policy class an alias names (``"MlpPolicy"``), or one line naming the close one.

    Raises:
        ValueError: For an unknown alias (SB3 says only ``Policy MLPPolicy unknown``).
    """
    if name in aliases:
        return aliases[name]
    by_case = {alias.lower(): alias for alias in aliases}
    close = by_case.get(str(name).lower()) or by_case.get(f"{str(name).lower()}policy")
    hint = f" Did you mean {close!r}?" if close else did_you_mean(name, aliases)
    raise ValueError(
        f"Unknown policy {name!r} for {trainer.__name__}.{hint} Choose one of "
        f"{sorted(aliases)}, or pass a policy class."
    )


def check_round_size(steps_per_round: Any) -> int:
    """``steps_per_round`` is an integer >= 1."""
    if isinstance(steps_per_round, bool) or not isinstance(steps_per_round, int | np.integer):
        raise TypeError(f"steps_per_round must be an integer, got {steps_per_round!r}.")
    if steps_per_round < 1:
        raise ValueError(
            f"steps_per_round (the round size) must be at least 1, got {steps_per_round}: a "
            "round has to collect data. Use e.g. steps_per_round=1000."
        )
    return int(steps_per_round)


def check_round_ends(round_ends: Any) -> str:
    """``round_ends`` is ``"steps"`` or ``"episode"``."""
    if round_ends not in ("steps", "episode"):
        raise ValueError(
            f"round_ends must be 'steps' or 'episode', got {round_ends!r}."
            f"{did_you_mean(round_ends, ['steps', 'episode'])}"
        )
    return str(round_ends)


def check_n_envs(n_envs: Any, env: Any) -> int:
    """``n_envs`` is an integer >= 1, and above 1 only for an env given by id."""
    if isinstance(n_envs, bool) or not isinstance(n_envs, int | np.integer):
        raise TypeError(f"n_envs must be an integer, got {n_envs!r}.")
    if n_envs < 1:
        raise ValueError(f"n_envs must be at least 1, got {n_envs}.")
    if n_envs > 1 and env is not None and not isinstance(env, str):
        raise ValueError(
            f"n_envs={n_envs} applies when env is an id; got {type(env).__name__}. Pass the id "
            "(e.g. 'CartPole-v1'), or build the VecEnv yourself (make_vec_env(..., n_envs=...))."
        )
    return int(n_envs)


COLLECTORS = ("local", "ray")
DEFAULT_WORKERS = 2
"""Ray workers when ``collector="ray"`` and ``num_workers`` is left out."""


def check_label_budget(label_budget: Any, collector: str) -> Any:
    """``label_budget`` as given, once it parses (:meth:`LabelBudget.parse`) and fits the collector.

    Raises:
        ValueError: For a budget that does not parse (naming the forms), or an interventions
            budget with ``collector="ray"`` (interventions are counted step by step here).
    """
    budget = LabelBudget.parse(label_budget)
    if collector == "ray" and budget is not None and budget.interventions:
        raise ValueError(
            'An interventions budget is counted step by step in this process; collector="ray" '
            "collects elsewhere: use the local collector, or a labels budget."
        )
    return label_budget


def check_collector(
    trainer: type,
    collector: Any,
    n_envs: int,
    num_workers: Any,
    envs_per_worker: Any,
    round_ends: str,
) -> tuple[int, int]:
    """The collector's name, and for Ray the workers and envs per worker (their product: envs).

    ``envs_per_worker`` defaults to ``n_envs / num_workers`` (``n_envs`` must divide), so that
    ``n_envs`` keeps meaning the run's envs and a Ray run equals a local run with as many; with
    ``n_envs`` left at 1, each worker holds one env.

    Raises:
        ValueError: For an unknown collector, a layout that does not divide, or a trainer whose
            rounds end as they go (they need the whole VecEnv in one process).
    """
    if collector not in COLLECTORS:
        raise ValueError(
            f"collector must be one of {COLLECTORS}, got {collector!r}."
            f"{did_you_mean(str(collector), COLLECTORS)}"
        )
    if collector == "local":
        ray_only = {"num_workers": num_workers, "envs_per_worker": envs_per_worker}
        given = [name for name, value in ray_only.items() if value is not None]
        if given:
            raise ValueError(
                f"{' and '.join(given)} apply to collector='ray', and this trainer collects "
                f"locally: pass collector='ray' to collect in Ray workers, or leave "
                f"{' and '.join(given)} out (n_envs={n_envs} sets the local envs)."
            )
        return 1, n_envs
    if num_workers is None:
        num_workers = DEFAULT_WORKERS
    for name, value in (("num_workers", num_workers), ("envs_per_worker", envs_per_worker)):
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1
        ):
            raise ValueError(f"{name} must be a positive integer, got {value!r}.")
    if envs_per_worker is None and n_envs == 1:
        envs_per_worker = 1  # n_envs left at its default: one env per worker
    elif envs_per_worker is None:
        if n_envs % num_workers:
            raise ValueError(
                f"n_envs={n_envs} envs cannot be shared evenly by num_workers={num_workers}: "
                "pass a multiple of num_workers, or envs_per_worker."
            )
        envs_per_worker = max(n_envs // num_workers, 1)
    elif n_envs not in (1, num_workers * envs_per_worker):
        raise ValueError(
            f"n_envs={n_envs} disagrees with num_workers={num_workers} x "
            f"envs_per_worker={envs_per_worker}: leave one of them out."
        )
    if not trainer.collects_remotely or round_ends != "steps":
        raise ValueError(
            f'{trainer.__name__} cannot collect with collector="ray": its rounds or episodes '
            "end as collection goes (forward training cuts episodes, HG-DAgger counts "
            'takeovers, round_ends="episode" counts episodes over all envs), which needs every '
            'env in one process. Use collector="local" (the default).'
        )
    return int(num_workers), int(envs_per_worker)


def check_eval_episodes(n_eval_episodes: Any, eval_source: Any) -> None:
    """``n_eval_episodes`` is a count >= 0, or ``"all"`` for an env with an episode list."""
    if isinstance(n_eval_episodes, str) and n_eval_episodes == "all":
        env = _probe_env(eval_source)
        if env is not None and not hasattr(env.unwrapped, "episodes_per_pass"):
            name = env.spec.id if env.spec is not None else type(env.unwrapped).__name__
            raise ValueError(
                "n_eval_episodes='all' needs an evaluation env that walks a fixed list of "
                f"episodes (one with episodes_per_pass, like DaggerGym/Handwriting-v0); {name} "
                "has none. Pass a number of episodes, e.g. n_eval_episodes=10."
            )
        return
    if (
        isinstance(n_eval_episodes, bool)
        or not isinstance(n_eval_episodes, int | np.integer)
        or n_eval_episodes < 0
    ):
        raise ValueError(
            f"n_eval_episodes must be a number >= 0 or 'all', got {n_eval_episodes!r}."
        )


def _probe_env(source: Any) -> gym.Env[Any, Any] | None:
    """One env like ``source`` (an id, an env, a DummyVecEnv's first) to read attributes of."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    if isinstance(source, str):
        return gym.make(source)
    if isinstance(source, gym.Env):
        return source
    if isinstance(source, DummyVecEnv):
        return source.envs[0]
    return None


def round_only_defaults(kwargs: dict[str, Any]) -> dict[str, Any]:
    """Defaults of the trainers that fit a fresh policy on each round's data only.

    SMILe, SEARN and forward training train the round's new policy on D_n alone and return
    their final (mixture or non-stationary) policy: their learner defaults to gradient steps
    on the new round (``"ogd"`` without step-size decay) and ``return_best`` to False.
    """
    kwargs = dict(kwargs)
    kwargs.setdefault("return_best", False)
    if kwargs.get("learner") in (None, "ogd"):
        kwargs["learner"] = "ogd"
        kwargs["learner_kwargs"] = {"decay": False, **(kwargs.get("learner_kwargs") or {})}
    return kwargs


def refuse_hedge(trainer: str, learner: Any) -> None:
    """Trainers that fit a new policy each round cannot use Hedge, which fits none.

    Raises:
        ValueError: For ``learner="hedge"`` (or a Hedge instance), saying what to use.
    """
    from dagger_gym.learners.hedge import Hedge

    if learner == "hedge" or isinstance(learner, Hedge):
        raise ValueError(
            f"{trainer} fits a new policy on each round's data, and Hedge fits none: it only "
            "reweighs a fixed set of policies. Use DAgger(..., learner='hedge', "
            "learner_kwargs={'candidates': [...]}) to choose among fixed policies, or a "
            f"gradient learner ('ogd', 'warm_ftl') with {trainer}."
        )
