"""``dagger-gym play``: a human is the expert, in a pygame window; the run is saved as in train.

With ``--algo dagger`` the human's keys label every frame while DAgger's mixture drives (the
human in round 1, the learner with probability 1 - beta_i after), as the reference's kart
experiment had a human steer (Ross, Gordon & Bagnell 2011, §5.1); with ``--algo hg-dagger`` the
learner drives and the human takes over by holding space, and only those steps are aggregated
(Kelly et al. 2019). With the robot-gated trainers the learner decides when to ask:
``--algo safe-dagger`` (Zhang & Cho 2017), ``lazy-dagger`` (Hoque et al. 2021) and
``thrifty-dagger`` (Hoque et al. 2021) let the learner drive while the window shows every frame
(no keys are read), and ask the human to take over only where their gate fires, the window's
status line saying why ("TAKE OVER: novelty (the learner asked)"); control returns once the
learner would act as the human does (SafeDAgger: once its classifier predicts no error),
and only the states the human drove are aggregated. ``--algo ensemble-dagger`` (Menda et al.
2019) labels every frame, as DAgger does, and executes the human's action where the learner's
ensemble is unsure. In round 1 of all four the human drives (the demonstrations the learner
starts from). ``--keys-script FILE`` replays keys from a file instead of the keyboard
(:class:`~dagger_gym.experts.ScriptedKeySource`), so that a run works headless with
``SDL_VIDEODRIVER=dummy``. The run folder holds what ``train`` writes: ``config.yml``,
``command.txt``, ``versions.yml``, ``progress.csv``, ``dataset.npz``, ``model.zip`` and
``learning_curve.png``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from dagger_gym.runs import (
    RunError,
    check_env_id,
    make_run,
    trainer_class,
    write_run_files,
)

__all__ = ["PLAYABLE", "add_play_arguments", "run_play"]

PLAYABLE = {
    "dagger": "DAgger: your keys label every frame; the learner drives with probability 1 - beta",
    "hg-dagger": "HG-DAgger: the learner drives; hold space to take over",
    "bc": "BC: you drive; every frame is a demonstration",
    "smile": "SMILe: your keys label every frame; the mixture drives",
    "safe-dagger": "SafeDAgger: the learner drives and asks you to take over where it would err",
    "lazy-dagger": (
        "LazyDAgger: the learner asks you to take over where it would err, until it agrees"
    ),
    "thrifty-dagger": (
        "ThriftyDAgger: the learner drives, asks you to take over where unsure (novelty) or at risk"
    ),
    "ensemble-dagger": (
        "EnsembleDAgger: your keys label every frame; you act where its ensemble is unsure"
    ),
}
"""The algorithms a human can be the expert of (those that only ask for the visited states'
labels: SEARN, AggreVaTe and forward training need a simulated expert's costs-to-go or
roll-outs), with the line the window shows."""

_GATED = ("safe-dagger", "lazy-dagger", "thrifty-dagger", "ensemble-dagger")
"""The robot-gated algorithms: the human drives round 1 (the demonstrations they start from)."""

_FIRST_ROUND = "you drive: your demonstrations train the learner's first policy"


def add_play_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``dagger-gym play``."""
    parser.add_argument("--env", required=True, help="env id, e.g. DaggerGym/Kart-v0")
    parser.add_argument("--algo", default="dagger", help=f"one of {', '.join(PLAYABLE)}")
    parser.add_argument("--rounds", type=_count, default=20, help="rounds to play (default 20)")
    parser.add_argument(
        "--steps-per-round",
        type=_count,
        help="env steps per round (default: the zoo's; the kart's lap is about 1,000)",
    )
    parser.add_argument("--rate", type=float, default=5.0, help="steps per second (0: no wait)")
    parser.add_argument(
        "--keys-script", help="replay keys from this file instead of the keyboard (headless)"
    )
    parser.add_argument("--screenshot", help="save the window as this PNG at the end")
    parser.add_argument("--scale", type=_count, help="scale factor of the frame in the window")
    parser.add_argument("--conf", help="a YAML file to use instead of zoo/<algo>.yml")
    parser.add_argument("--variant", help="a named zoo variant (the key ENV_ID@VARIANT)")
    parser.add_argument(
        "--hyperparams", nargs="*", metavar="KEY=VALUE", help="override zoo hyperparameters"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--log-folder", default="logs", help="where run folders go")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (0: default)")
    parser.add_argument("--verbose", type=int, default=1)


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def run_play(args: argparse.Namespace, overrides: dict[str, Any], run_dir: Path) -> Path:
    """Play ``args.rounds`` rounds of ``args.algo`` with the human as the expert; save the run.

    Args:
        args: The parsed ``play`` arguments (``args.argv``: the command line, for the record).
        overrides: The ``--hyperparams`` overrides, checked by the CLI.
        run_dir: The run folder (the CLI chose it, and removes it if the session fails
            before a round is saved).

    Returns:
        The run folder.

    Raises:
        RunError: For an algorithm a human cannot label, an unknown env, a bad key script, or
            an env that cannot render frames.
    """
    import torch
    from stable_baselines3.common.logger import configure

    trainer = trainer_class(args.algo)  # an unknown name first: "did you mean"
    if args.algo not in PLAYABLE:
        raise RunError(
            f"play cannot run {args.algo!r} with a human expert: it needs the expert's "
            f"costs-to-go or roll-outs, which a human cannot give; use one of {sorted(PLAYABLE)}."
        )
    if args.rate < 0:
        raise RunError(f"--rate must be >= 0 steps per second (0: no waiting), got {args.rate}.")
    if args.threads:
        torch.set_num_threads(args.threads)
    check_env_id(args.env)
    steps = args.steps_per_round or _zoo_round_size(args, trainer, overrides)
    overrides = {**overrides, "steps_per_round": steps, "n_envs": 1}
    overrides["n_timesteps"] = args.rounds * steps
    if args.algo == "hg-dagger":
        overrides["gate"] = "expert"  # the human's takeover key, not the zoo's discrepancy gate
    human = _human_expert(args, trainer, overrides)
    model, n_timesteps, resolved = make_run(
        args.algo,
        args.env,
        args.variant,
        overrides,
        args.seed,
        args.verbose,
        args.conf,
        expert=human,
        env_kwargs_update={"render_mode": "rgb_array"},
        checkpoint_dir=run_dir,
    )
    resolved.update(
        {
            "seed": args.seed,
            "algo": args.algo,
            "env": args.env,
            "variant": args.variant,
            "expert": "human",
            "rate": args.rate,
            "keys_script": args.keys_script,
        }
    )
    write_run_files(run_dir, resolved, ["dagger-gym", *args.argv])
    model.set_logger(configure(str(run_dir), ["stdout", "csv", "tensorboard"]))
    try:
        model.learn(n_timesteps, callback=_human_callback(human, args.algo))
        model.save(run_dir / "model.zip")  # the session's labels first, then the screenshot
        model.save_dataset(run_dir / "dataset.npz")
        if args.screenshot:
            human.screenshot(args.screenshot)
    finally:
        human.close()
    rounds = len(model.round_history)
    if rounds:
        from dagger_gym.plotting import no_curve_message, plot_learning_curve

        metric = model.learning_curve_metric
        if plot_learning_curve(run_dir, metric, args.algo, args.env) is None:
            print(no_curve_message(run_dir, metric))
    stopped = " (stopped by the human)" if human.stop_requested else ""
    watched = f" for {human.frames_watched} frames watched" if human.frames_watched else ""
    print(
        f"Run written to {run_dir}: {rounds} round(s){stopped}, {human.labels_given} human "
        f"labels{watched}, {len(model.dataset)} samples aggregated"
    )
    return run_dir


def _zoo_round_size(args: argparse.Namespace, trainer: type, overrides: dict[str, Any]) -> int:
    from dagger_gym.zoo import load_hyperparams

    params = load_hyperparams(args.algo, args.env, trainer, args.conf, overrides, args.variant)
    return int(params.get("steps_per_round", 1000))


def _human_expert(args: argparse.Namespace, trainer: type, overrides: dict[str, Any]) -> Any:
    """The human expert for the env's action space, with the keyboard or the key script."""
    import gymnasium as gym

    from dagger_gym.experts import HumanExpert, ScriptedKeySource
    from dagger_gym.zoo import load_hyperparams

    params = load_hyperparams(args.algo, args.env, trainer, args.conf, overrides, args.variant)
    env_kwargs = {**(params.get("env_kwargs") or {}), "render_mode": "rgb_array"}
    try:
        probe = gym.make(args.env, **env_kwargs)
    except (TypeError, ValueError, gym.error.Error) as error:
        raise RunError(f"cannot make {args.env} with {env_kwargs} to show it: {error}") from error
    action_space = probe.action_space
    probe.close()
    source = None
    if args.keys_script:
        try:
            source = ScriptedKeySource.from_file(args.keys_script)
        except OSError as error:
            raise RunError(f"cannot read the key script {args.keys_script}: {error}") from error
        except ValueError as error:
            raise RunError(str(error)) from error
    try:
        return HumanExpert(
            action_space, source, rate=args.rate, scale=args.scale, caption=PLAYABLE[args.algo]
        )
    except (TypeError, ValueError) as error:  # no default keys, a key the script mistyped
        raise RunError(f"{args.keys_script or 'the keyboard'}: {error}") from error


def _human_callback(human: Any, algo: str) -> Any:
    """An SB3 callback: the round in the window's caption; stop once the human quits."""
    from stable_baselines3.common.callbacks import BaseCallback

    class HumanCallback(BaseCallback):
        """Shows the round in the window; stops training once the human quits."""

        def _on_step(self) -> bool:
            round_number = len(self.model.round_history) + 1  # type: ignore[attr-defined]
            line = _FIRST_ROUND if algo in _GATED and round_number == 1 else PLAYABLE[algo]
            human.caption = f"round {round_number} - {line}"
            return not human.stop_requested

    return HumanCallback()
