"""``dagger-gym``: train from the zoo, evaluate, plot and list (like rl-baselines3-zoo's scripts).

Examples::

    dagger-gym train --algo dagger --env CartPole-v1
    dagger-gym train --algo bc --env Pendulum-v1 --hyperparams rollout_steps=1000 --seed 3
    dagger-gym eval --algo dagger --env CartPole-v1 --model logs/dagger/CartPole-v1_1
    dagger-gym plot logs/dagger/CartPole-v1_1 logs/bc/CartPole-v1_1 --output curves.png
    dagger-gym list
"""

from __future__ import annotations

import argparse
import difflib
import platform
import shlex
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

import yaml

__all__ = ["main"]


def _algos() -> dict[str, Any]:
    from dagger_gym.trainers import ALGOS

    return ALGOS


def _trainer(algo: str) -> Any:
    algos = _algos()
    if algo not in algos:
        close = difflib.get_close_matches(algo, list(algos), n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise SystemExit(f"error: unknown algorithm {algo!r}.{hint} Known: {sorted(algos)}.")
    return algos[algo]


def _check_env_id(env_id: str) -> None:
    import gymnasium as gym

    import dagger_gym  # noqa: F401  (registers the DaggerGym ids)

    try:
        gym.spec(env_id)
    except gym.error.Error as error:
        close = difflib.get_close_matches(env_id, list(gym.registry), n=3, cutoff=0.6)
        hint = f" Did you mean {', '.join(map(repr, close))}?" if close else ""
        raise SystemExit(f"error: unknown env id {env_id!r}.{hint} ({error})") from None


def _run_dir(log_folder: Path, algo: str, env_id: str, variant: str | None = None) -> Path:
    base = log_folder / algo
    stem = env_id.replace("/", "-").replace(":", "-") + (f"@{variant}" if variant else "")
    index = 1
    while (base / f"{stem}_{index}").exists():
        index += 1
    return base / f"{stem}_{index}"


def _versions() -> dict[str, str]:
    versions = {"python": platform.python_version()}
    for package in ("dagger-gym", "gymnasium", "stable-baselines3", "torch", "numpy"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = "not installed"
    return versions


def _make_training_env(trainer: Any, env_id: str, n_envs: int, env_kwargs: dict[str, Any]) -> Any:
    from stable_baselines3.common.env_util import make_vec_env

    from dagger_gym.experts import expert_for

    expert = expert_for(env_id, **env_kwargs)
    env = make_vec_env(
        env_id,
        n_envs=n_envs,
        env_kwargs=env_kwargs,
        wrapper_class=trainer.wrap_training_env,
        wrapper_kwargs={"expert": expert},
    )
    return env, expert


def make_run(
    algo: str,
    env_id: str,
    variant: str | None = None,
    overrides: dict[str, Any] | None = None,
    seed: int = 0,
    verbose: int = 0,
    conf_file: str | None = None,
    **trainer_kwargs: Any,
) -> tuple[Any, int, dict[str, Any]]:
    """Build a trainer from the zoo, as ``dagger-gym train`` does.

    Args:
        algo: Algorithm name.
        env_id: The task.
        variant: A zoo variant (``ENV_ID@VARIANT``).
        overrides: Hyperparameters that win over the zoo's.
        seed: The seed.
        verbose: Verbosity of the trainer.
        conf_file: A YAML file to use instead of the shipped zoo file.
        **trainer_kwargs: Extra constructor arguments (``checkpoint_dir``, ...).

    Returns:
        The trainer, the number of timesteps to learn, and the resolved hyperparameters.

    Raises:
        SystemExit: For an unknown algorithm or env id (naming the closest).
        dagger_gym.zoo.ZooError: For unknown zoo keys or variants.
    """
    from dagger_gym.zoo import load_hyperparams

    trainer = _trainer(algo)
    _check_env_id(env_id)
    params = load_hyperparams(algo, env_id, trainer, conf_file, overrides, variant)
    resolved = dict(params)
    n_timesteps = int(params.pop("n_timesteps", 10_000))
    policy = params.pop("policy", "MlpPolicy")
    env_kwargs = params.pop("env_kwargs", None) or {}
    n_envs = int(params.pop("n_envs", 1))
    env, expert = _make_training_env(trainer, env_id, n_envs, env_kwargs)
    model = trainer(
        policy, env, expert=expert, seed=seed, verbose=verbose, **params, **trainer_kwargs
    )
    return model, n_timesteps, resolved


def train(args: argparse.Namespace) -> Path:
    """Train ``args.algo`` on ``args.env`` from the zoo and write the run folder."""
    import torch
    from stable_baselines3.common.logger import configure

    from dagger_gym.plotting import plot_runs
    from dagger_gym.zoo import ZooError, parse_overrides

    if args.threads:
        torch.set_num_threads(args.threads)
    overrides = parse_overrides(args.hyperparams or [])
    if args.n_timesteps:
        overrides["n_timesteps"] = args.n_timesteps
    run_dir = _run_dir(Path(args.log_folder), args.algo, args.env, args.variant)
    try:
        model, n_timesteps, resolved = make_run(
            args.algo,
            args.env,
            args.variant,
            overrides,
            args.seed,
            args.verbose,
            args.conf,
            checkpoint_dir=run_dir,
        )
    except ZooError as error:
        raise SystemExit(f"error: {error}") from None
    run_dir.mkdir(parents=True)
    resolved.update(
        {"seed": args.seed, "algo": args.algo, "env": args.env, "variant": args.variant}
    )
    (run_dir / "config.yml").write_text(yaml.safe_dump(resolved, sort_keys=True))
    (run_dir / "command.txt").write_text(shlex.join(["dagger-gym", *sys.argv[1:]]) + "\n")
    (run_dir / "versions.yml").write_text(yaml.safe_dump(_versions(), sort_keys=True))
    model.set_logger(configure(str(run_dir), ["stdout", "csv", "tensorboard"]))
    model.learn(n_timesteps, progress_bar=args.progress_bar)
    model.save(run_dir / "model.zip")
    model.save_dataset(run_dir / "dataset.npz")
    metric = (
        "eval/char_accuracy" if _has_column(run_dir, "eval/char_accuracy") else "eval/mean_reward"
    )
    plot_runs([run_dir], run_dir / "learning_curve.png", metric, names=[args.algo], title=args.env)
    print(f"Run written to {run_dir}")
    return run_dir


def _has_column(run_dir: Path, column: str) -> bool:
    with open(run_dir / "progress.csv", encoding="utf-8") as handle:
        return column in handle.readline().strip().split(",")


def evaluate(args: argparse.Namespace) -> tuple[float, float]:
    """Evaluate a saved model on its task; prints and returns the mean and std of the return."""
    import gymnasium as gym
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    trainer = _trainer(args.algo)
    _check_env_id(args.env)
    path = Path(args.model)
    env_kwargs: dict[str, Any] = {}
    if path.is_dir():
        config = path / "config.yml"
        if config.exists():
            # The run's evaluation setting (held-out folds) over its training one.
            content = yaml.safe_load(config.read_text()) or {}
            env_kwargs = {
                **(content.get("env_kwargs") or {}),
                **(content.get("eval_env_kwargs") or {}),
            }
        path = path / "model.zip"
    if not path.exists():
        raise SystemExit(f"error: no model at {path}; give a run folder or a model.zip.")
    env = Monitor(gym.make(args.env, **env_kwargs))
    model = trainer.load(path)
    env.reset(seed=args.seed)
    mean, std = evaluate_policy(model, env, n_eval_episodes=args.n_episodes, deterministic=True)
    print(
        f"{args.algo} on {args.env}: mean return {mean:.2f} +/- {std:.2f} "
        f"over {args.n_episodes} episodes"
    )
    return float(mean), float(std)


def plot(args: argparse.Namespace) -> Path:
    """Plot several runs together (one line each) against expert labels."""
    from dagger_gym.plotting import plot_runs

    names = args.names.split(",") if args.names else [_run_name(Path(r)) for r in args.runs]
    output = plot_runs(args.runs, args.output, metric=args.metric, names=names, title=args.title)
    print(f"Wrote {output}")
    return output


def _run_name(run_dir: Path) -> str:
    config = run_dir / "config.yml"
    if config.exists():
        content = yaml.safe_load(config.read_text()) or {}
        return f"{content.get('algo', run_dir.parent.name)} ({run_dir.name})"
    return run_dir.name


def list_tasks(args: argparse.Namespace) -> None:
    """Print the algorithms, the zoo's env ids per algorithm, and the tasks with experts."""
    from dagger_gym.experts import shipped_expert_ids
    from dagger_gym.zoo import available_algos, read_zoo

    print("algorithms:", ", ".join(sorted(_algos())))
    for algo in available_algos():
        ids = [key for key in read_zoo(algo) if key != "default"]
        print(f"zoo/{algo}.yml:", ", ".join(ids))
    import gymnasium as gym

    import dagger_gym  # noqa: F401

    own = sorted(i for i in gym.registry if i.startswith("DaggerGym/"))
    print("tasks with an expert:", ", ".join([*shipped_expert_ids(), *own]))


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``dagger-gym``."""
    parser = argparse.ArgumentParser(prog="dagger-gym", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)

    train_parser = commands.add_parser("train", help="train an algorithm on a task from the zoo")
    train_parser.add_argument("--algo", required=True, help="algorithm (see `dagger-gym list`)")
    train_parser.add_argument("--env", required=True, help="env id, e.g. CartPole-v1")
    train_parser.add_argument("--conf", help="a YAML file to use instead of zoo/<algo>.yml")
    train_parser.add_argument("--variant", help="a named zoo variant (the key ENV_ID@VARIANT)")
    train_parser.add_argument(
        "--hyperparams", nargs="*", metavar="KEY=VALUE", help="override zoo hyperparameters"
    )
    train_parser.add_argument("--seed", type=int, default=0)
    train_parser.add_argument("--n-timesteps", type=int, help="env steps to collect (zoo default)")
    train_parser.add_argument("--log-folder", default="logs", help="where run folders go")
    train_parser.add_argument(
        "--threads", type=int, default=1, help="torch threads (0: torch's default)"
    )
    train_parser.add_argument("--verbose", type=int, default=1)
    train_parser.add_argument("--progress-bar", action="store_true")
    train_parser.set_defaults(handler=train)

    eval_parser = commands.add_parser("eval", help="evaluate a saved model")
    eval_parser.add_argument("--algo", required=True)
    eval_parser.add_argument("--env", required=True)
    eval_parser.add_argument("--model", required=True, help="a run folder or a model.zip")
    eval_parser.add_argument("--n-episodes", type=int, default=20)
    eval_parser.add_argument("--seed", type=int, default=0)
    eval_parser.set_defaults(handler=evaluate)

    plot_parser = commands.add_parser("plot", help="plot runs against expert labels")
    plot_parser.add_argument("runs", nargs="+", help="run folders")
    plot_parser.add_argument("--output", default="learning_curves.png")
    plot_parser.add_argument("--metric", default="eval/mean_reward")
    plot_parser.add_argument("--names", help="comma-separated legend names")
    plot_parser.add_argument("--title")
    plot_parser.set_defaults(handler=plot)

    list_parser = commands.add_parser("list", help="list algorithms, zoo entries and tasks")
    list_parser.set_defaults(handler=list_tasks)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``dagger-gym`` command."""
    args = build_parser().parse_args(argv)
    args.handler(args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
