"""``dagger-gym train`` and ``dagger-gym play``: the commands that write a run folder.

Everything a command can refuse is checked before the run folder is made (the log folder, the
collector's flags, the extras, the Ray cluster, ``--screenshot``), and a command that fails
before its first round is saved removes the folder again
(:func:`~dagger_gym.runs.removed_on_failure`): a failed command leaves no ``<env>_<n>`` behind,
so the next run's number is the one the README names.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from dagger_gym.cli.common import CommandError, one_line, parse_hyperparams
from dagger_gym.extras import require_extra
from dagger_gym.runs import (
    check_log_folder,
    make_run,
    next_run_dir,
    removed_on_failure,
    write_run_files,
)
from dagger_gym.trainers.collectors.ray.cluster import RayCollectorError

__all__ = ["SCREENSHOT_FORMATS", "play", "train"]

_RAY_FLAGS = {
    "num_workers": "--num-workers",
    "envs_per_worker": "--envs-per-worker",
    "ray_address": "--ray-address",
}
"""The settings (and their flags) that only Ray collection uses."""

SCREENSHOT_FORMATS = (".png", ".jpg", ".jpeg", ".bmp", ".tga")
"""The extensions ``pygame.image.save`` writes (it picks the format by the extension)."""


def train(args: argparse.Namespace) -> Path:
    """Train ``args.algo`` on ``args.env`` from the zoo and write the run folder."""
    import torch
    from stable_baselines3.common.logger import configure

    overrides = parse_hyperparams(args.hyperparams or [])
    if args.n_timesteps is not None:
        overrides["n_timesteps"] = args.n_timesteps
    for key in ("collector", *_RAY_FLAGS):
        if getattr(args, key) is not None:
            overrides[key] = getattr(args, key)
    _check_ray_flags(args, overrides)
    check_log_folder(args.log_folder)
    if args.threads:
        torch.set_num_threads(args.threads)
    run_dir = next_run_dir(args.log_folder, args.algo, args.env, args.variant)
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
    if resolved.get("collector") == "ray":
        _attach_ray(resolved.get("ray_address"))
    resolved.update(
        {"seed": args.seed, "algo": args.algo, "env": args.env, "variant": args.variant}
    )
    with removed_on_failure(run_dir):
        write_run_files(run_dir, resolved, ["dagger-gym", *args.argv])
        model.set_logger(configure(str(run_dir), ["stdout", "csv", "tensorboard"]))
        try:
            model.learn(n_timesteps, progress_bar=args.progress_bar)
        except RayCollectorError as error:  # a lost node, timed-out shards: the rounds are kept
            raise CommandError(one_line(error)) from error
    model.save(run_dir / "model.zip")
    model.save_dataset(run_dir / "dataset.npz")
    _learning_curve(run_dir, model.learning_curve_metric, args.algo, args.env)
    print(f"Run written to {run_dir}")
    return run_dir


def play(args: argparse.Namespace) -> Path:
    """Play rounds with the human as the expert (:mod:`dagger_gym.play`); write the run folder."""
    from dagger_gym.play import run_play

    overrides = parse_hyperparams(args.hyperparams or [])
    _check_screenshot(args.screenshot)
    check_log_folder(args.log_folder)
    require_extra("human", "dagger-gym play (its window and keyboard are pygame's)")
    run_dir = next_run_dir(args.log_folder, args.algo, args.env, args.variant)
    with removed_on_failure(run_dir):  # the folder run_play makes, if it fails before a round
        return run_play(args, overrides, run_dir)


def _check_ray_flags(args: argparse.Namespace, overrides: dict[str, Any]) -> None:
    """Refuse Ray's settings for a run that collects locally (they would be ignored)."""
    given = [f"{flag} {overrides[key]}" for key, flag in _RAY_FLAGS.items() if key in overrides]
    if not given:
        return
    collector = overrides["collector"] if "collector" in overrides else _zoo_collector(args)
    if collector == "ray":
        return
    flags = " and ".join(flag for key, flag in _RAY_FLAGS.items() if key in overrides)
    raise CommandError(
        f"{' and '.join(given)}: Ray settings, but this run collects locally: "
        f"pass --collector ray to collect with Ray, or drop {flags} "
        "(--hyperparams n_envs=N sets the local envs)."
    )


def _zoo_collector(args: argparse.Namespace) -> Any:
    """The collector the zoo entry of the run sets, if any."""
    from dagger_gym.zoo import ZooError, read_zoo

    try:
        zoo = read_zoo(args.algo, args.conf)
    except ZooError:  # make_run reports it, with its fix
        return None
    key = f"{args.env}@{args.variant}" if args.variant else args.env
    entry = zoo.get(key, zoo.get("default"))
    return entry.get("collector") if isinstance(entry, dict) else None


def _attach_ray(address: str | None) -> None:
    """Import Ray and attach to the cluster now, before the run folder is made."""
    require_extra("ray", "--collector ray")
    from dagger_gym.trainers.collectors.ray import connect, import_ray

    ray = import_ray()
    if ray.is_initialized():
        return
    try:
        connect(ray, address)
    except (ConnectionError, RuntimeError, ValueError) as error:
        message = one_line(error).replace("pass ray_address=None", "drop --ray-address")
        raise CommandError(message) from error


def _check_screenshot(path: str | None) -> None:
    """Refuse a ``--screenshot`` that could not be written, before the session starts."""
    if path is None:
        return
    target = Path(path)
    if target.is_dir():
        raise CommandError(
            f"--screenshot {path} is a folder: give the image file, e.g. {target / 'window.png'}."
        )
    if target.suffix.lower() not in SCREENSHOT_FORMATS:
        raise CommandError(
            f"--screenshot {path}: pygame saves {', '.join(SCREENSHOT_FORMATS)} images; end the "
            "name with one of them."
        )
    folder = target.parent
    if not folder.is_dir():
        raise CommandError(
            f"--screenshot {path}: there is no folder {folder} to save it in; create it first "
            f"(mkdir -p {folder}) or give another path."
        )
    if not os.access(folder, os.W_OK):
        raise CommandError(f"--screenshot {path}: the folder {folder} is not writable.")


def _learning_curve(run_dir: Path, default_metric: str, algo: str, env_id: str) -> None:
    """Draw ``learning_curve.png``, or say why there is none (a run without evaluation)."""
    from dagger_gym.plotting import no_curve_message, plot_learning_curve

    if plot_learning_curve(run_dir, default_metric, algo, env_id) is None:
        print(no_curve_message(run_dir, default_metric))
