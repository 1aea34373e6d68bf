"""Kill a checkpointed DAgger run on CartPole-v1 at random moments; nothing complete may be lost.

A child process trains ``DAgger("MlpPolicy", "CartPole-v1", steps_per_round=200,
checkpoint_dir=FOLDER)``, or continues with ``DAgger.resume(FOLDER, "CartPole-v1")`` and
``learn(N, reset_num_timesteps=False)``, and prints a marker line as it enters each phase of a
round (collection, update, evaluation, the dataset write, the model write). The parent kills it
with SIGKILL, either at a random time after its start or a random fraction of a phase's measured
length after its k-th marker (so that the short checkpoint writes are hit often); the last
marker the child wrote tells the phase it died in. After every kill the parent checks that

1. ``dataset.npz`` loads with ``AggregatedDataset.load`` and ``model.zip`` with ``DAgger.load``;
2. every round once seen complete (in the dataset and counted by the model's ``_round``) is
   still there with the same observations and labels; only the round the dataset holds beyond
   the model's counter (a kill between the two writes) may be dropped and collected again;
3. the next start resumes the last complete round, or finds nothing to resume only when no
   ``model.zip`` was ever written (then it starts afresh in the same folder).

Exits non-zero when a file fails to load, a round is lost or a resume fails.

    python benchmarks/fault_injection.py [--kills 50] [--seed 0] [--folder DIR]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import selectors
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch

from dagger_gym.data import AggregatedDataset
from dagger_gym.trainers import DAgger
from dagger_gym.trainers.files.checkpoint import NothingToResumeError

STEPS_PER_ROUND = 200
ENV_ID = "CartPole-v1"
TRAINER_KWARGS: dict[str, Any] = {
    "steps_per_round": STEPS_PER_ROUND,
    "n_eval_episodes": 2,
    "learner_kwargs": {"gradient_steps": 200},
}
# Where the parent aims; "timed" kills at a random time after the child's start.
TARGETS = ("timed", "collect", "update", "eval", "write-dataset", "write-model")
TARGET_WEIGHTS = (0.2, 0.12, 0.12, 0.12, 0.22, 0.22)
PHASES = ("start", "resume", "collect", "update", "eval", "write-dataset", "write-model", "other")
# Phase lengths (s) used until the parent has seen the child's markers (then: their median).
DEFAULT_LENGTHS = {"collect": 0.06, "update": 0.2, "eval": 0.1}
# A targeted kill comes up to this many phase lengths after the marker: a third land just after
# the phase (right after a checkpoint write, for instance).
OVERSHOOT = 1.5
# Kills aimed at the first round while no model.zip exists, to test "nothing to resume".
FIRST_ROUND_KILLS = 6


# ---------------------------------------------------------------------------- the child
def _announce(phase: str, model: Any = None) -> None:
    # One write per line, flushed: a line in the pipe was written before the kill.
    sys.stdout.write(f"phase {phase} {getattr(model, '_round', 0)}\n")
    sys.stdout.flush()


def _marked(function: Any, phase: str) -> Any:
    def wrapper(self: Any, *args: Any, **kwargs: Any) -> Any:
        _announce(phase, self)
        result = function(self, *args, **kwargs)
        _announce("write-model" if phase == "write-dataset" else "other", self)
        return result

    return wrapper


def _instrument() -> None:
    """Announce each phase of a round; the dataset write is followed by the model write."""
    import dagger_gym.trainers.imitation.base as base

    for name, phase in (
        ("_collect_round", "collect"),
        ("_update_policy", "update"),
        ("_evaluate_round", "eval"),
        ("save_dataset", "write-dataset"),
    ):
        setattr(DAgger, name, _marked(getattr(DAgger, name), phase))
    write_checkpoint = base.write_checkpoint

    def marked_write(model: Any, folder: Any) -> None:
        write_checkpoint(model, folder)
        _announce("other", model)

    base.write_checkpoint = marked_write  # type: ignore[assignment]


def run_child(folder: Path, seed: int) -> None:
    """Resume the run in ``folder`` (or start it) and train until killed."""
    torch.set_num_threads(1)
    _instrument()
    _announce("resume")
    budget = STEPS_PER_ROUND * 100_000  # never reached: the parent kills first
    try:
        model = DAgger.resume(folder, ENV_ID)
    except NothingToResumeError:
        print("fresh", flush=True)
        model = DAgger("MlpPolicy", ENV_ID, checkpoint_dir=folder, seed=seed, **TRAINER_KWARGS)
        model.learn(budget)
        return
    assert model.dataset is not None
    print(f"resumed {model._round} {len(model.dataset)}", flush=True)
    model.learn(budget, reset_num_timesteps=False)


# ---------------------------------------------------------------------------- the parent
class Death(NamedTuple):
    """How a child ended: the phase it was killed in, what it said about its start."""

    phase: str
    start_report: str | None
    killed: bool
    returncode: int | None


@dataclass
class Killer:
    """Runs children and kills each at a planned moment; learns the phases' lengths."""

    rng: np.random.Generator
    command: list[str]
    stderr_path: Path
    lengths: dict[str, list[float]] = field(default_factory=dict)

    def _length(self, phase: str) -> float:
        seen = self.lengths.get(phase)
        return float(np.median(seen[-20:])) if seen else DEFAULT_LENGTHS.get(phase, 0.01)

    def run_once(self, first_round: bool) -> Death:
        """Start a child, kill it as planned, and read its last marker.

        Args:
            first_round: Aim at the first marker of the target phase (while the folder holds
                no model, so that some kills come before the first checkpoint is complete).
        """
        target = str(self.rng.choice(TARGETS, p=TARGET_WEIGHTS))
        occurrence, fraction = int(self.rng.integers(1, 4)), float(self.rng.random())
        occurrence = 1 if first_round else occurrence
        started = time.monotonic()
        deadline = started + 0.5 + 4.5 * fraction if target == "timed" else None
        with open(self.stderr_path, "wb") as stderr:
            child = subprocess.Popen(self.command, stdout=subprocess.PIPE, stderr=stderr)
        assert child.stdout is not None
        lines: list[str] = []
        pending, seen, last = b"", 0, ("start", started)
        selector = selectors.DefaultSelector()
        selector.register(child.stdout, selectors.EVENT_READ)
        killed = False
        while True:
            timeout = None if deadline is None else max(deadline - time.monotonic(), 0.0)
            if timeout == 0.0:
                os.kill(child.pid, signal.SIGKILL)
                killed = True
                break
            if not selector.select(timeout):
                continue
            chunk = os.read(child.stdout.fileno(), 65536)
            if not chunk:
                break  # the child ended by itself
            now = time.monotonic()
            *complete, pending = (pending + chunk).split(b"\n")
            for raw in complete:
                line = raw.decode()
                lines.append(line)
                if not line.startswith("phase "):
                    continue
                self.lengths.setdefault(last[0], []).append(now - last[1])
                last = (line.split()[1], now)
                seen += last[0] == target
                if deadline is None and seen == occurrence:
                    deadline = now + OVERSHOOT * fraction * self._length(target)
        selector.close()
        returncode = child.wait()
        lines += [raw.decode() for raw in child.stdout.read().split(b"\n")[:-1]]
        child.stdout.close()
        phases = [line.split()[1] for line in lines if line.startswith("phase ")]
        reports = [line for line in lines if line.startswith(("fresh", "resumed"))]
        return Death(
            phases[-1] if phases else "start", next(iter(reports), None), killed, returncode
        )


@dataclass
class FolderState:
    """What a user finds in the folder: each round's label count and hash, the model's round."""

    model_round: int = 0  # 0: no model.zip that loads (rounds are numbered from 1)
    rounds: dict[int, tuple[int, str]] = field(default_factory=dict)
    load_failures: list[str] = field(default_factory=list)
    temporaries: int = 0

    @property
    def has_model(self) -> bool:
        return self.model_round > 0

    @property
    def labels_kept_by_resume(self) -> int:
        return sum(n for r, (n, _) in self.rounds.items() if r <= self.model_round)


def _round_hash(dataset: AggregatedDataset, indices: np.ndarray) -> str:
    digest = hashlib.sha256()
    observations = dataset.observations
    parts = (
        [observations[key] for key in sorted(observations)]
        if isinstance(observations, dict)
        else [observations]
    )
    for array in [*parts, dataset.actions]:
        digest.update(np.ascontiguousarray(array[indices]).tobytes())
    return digest.hexdigest()


def inspect_folder(folder: Path) -> FolderState:
    """Load every file a user would load; hash each round of the dataset."""
    state = FolderState(temporaries=sum(1 for p in folder.glob(".*") if "tmp" in p.name))
    if (folder / "dataset.npz").exists():
        try:
            dataset = AggregatedDataset.load(folder / "dataset.npz")
        except Exception as exc:  # any failure to load is what we count
            state.load_failures.append(f"dataset.npz: {type(exc).__name__}: {exc}")
        else:
            for number in np.unique(dataset.rounds):
                indices = dataset.round_indices(int(number))
                state.rounds[int(number)] = (len(indices), _round_hash(dataset, indices))
    if (folder / "model.zip").exists():
        try:
            state.model_round = int(DAgger.load(folder / "model.zip")._round)
        except Exception as exc:
            state.load_failures.append(f"model.zip: {type(exc).__name__}: {exc}")
    return state


@dataclass
class Ledger:
    """The rounds known complete, with their label counts and hashes."""

    complete: dict[int, tuple[int, str]] = field(default_factory=dict)
    lost: set[int] = field(default_factory=set)
    dataset_ahead: int = 0

    def check(self, state: FolderState) -> list[str]:
        """Compare the folder with what was complete; returns the problems found."""
        if state.load_failures:
            return []  # counted as load failures; the rounds are checked at the next kill
        problems = []
        missing = [n for n in range(1, state.model_round + 1) if n not in state.rounds]
        changed = [
            n
            for n, record in self.complete.items()
            if state.rounds.get(n) != record or n > state.model_round
        ]
        for number in sorted({*missing, *changed} - self.lost):
            self.lost.add(number)
            problems.append(f"round {number} lost or changed (model round {state.model_round})")
        ahead = [number for number in state.rounds if number > state.model_round]
        if ahead and max(ahead) > state.model_round + 1:
            problems.append(f"dataset rounds {ahead} beyond model round {state.model_round} + 1")
        self.dataset_ahead += bool(ahead)
        for number, record in state.rounds.items():
            if number <= state.model_round:
                self.complete.setdefault(number, record)
        return problems


def check_start(report: str | None, before: FolderState) -> str | None:
    """Whether the child's start agrees with the folder it started from."""
    if report is None:
        return None  # killed before resume returned
    if report == "fresh":
        return "nothing to resume although model.zip was there" if before.has_model else None
    _, number, labels = report.split()
    expected = (before.model_round, before.labels_kept_by_resume)
    if not before.has_model or (int(number), int(labels)) != expected:
        return f"resume gave round {number} with {labels} labels; expected {expected}"
    return None


def final_resume(folder: Path, ledger: Ledger, before: FolderState) -> list[str]:
    """Resume in this process (or start afresh), run one more round, check the folder again."""
    try:
        model = DAgger.resume(folder, ENV_ID)
        assert model.dataset is not None
        report = f"resumed {model._round} {len(model.dataset)}"
    except NothingToResumeError:
        model = DAgger("MlpPolicy", ENV_ID, checkpoint_dir=folder, seed=0, **TRAINER_KWARGS)
        report = "fresh"
    except Exception as exc:  # a failed resume is what we report
        return [f"resume failed: {type(exc).__name__}: {exc}"]
    started = check_start(report, before)
    model.learn(STEPS_PER_ROUND, reset_num_timesteps=False)  # one round more
    state = inspect_folder(folder)
    return [p for p in [started, *state.load_failures, *ledger.check(state)] if p]


@dataclass
class Tally:
    """The counts the table prints."""

    phases: Counter[str] = field(default_factory=Counter)
    load_failures: int = 0
    nothing_to_resume: int = 0
    left_temporaries: int = 0
    problems: list[str] = field(default_factory=list)


def kill_repeatedly(
    killer: Killer, folder: Path, kills: int, verbose: bool
) -> tuple[Tally, Ledger]:
    """Kill ``kills`` children, checking the folder after each; then resume once more."""
    tally, ledger, before = Tally(), Ledger(), FolderState()
    for kill in range(1, kills + 1):
        death = killer.run_once(not before.has_model and kill <= FIRST_ROUND_KILLS)
        if not death.killed:
            tail = killer.stderr_path.read_text()[-2000:]
            tally.problems.append(f"kill {kill}: the child exited ({death.returncode}):\n{tail}")
            return tally, ledger
        tally.phases[death.phase] += 1
        tally.nothing_to_resume += death.start_report == "fresh" and kill > 1
        state = inspect_folder(folder)
        tally.left_temporaries += state.temporaries > before.temporaries
        tally.load_failures += len(state.load_failures)
        found = [check_start(death.start_report, before), *state.load_failures]
        found += ledger.check(state)
        tally.problems += [f"kill {kill} ({death.phase}): {p}" for p in found if p]
        before = state if not state.load_failures else before
        if verbose:
            print(
                f"kill {kill:>3}: {death.phase:<13} model round {state.model_round:>3}, "
                f"dataset rounds {len(state.rounds):>3}, start: {death.start_report}",
                flush=True,
            )
    if not tally.problems:
        tally.problems += [f"final resume: {p}" for p in final_resume(folder, ledger, before)]
    return tally, ledger


def run_parent(args: argparse.Namespace) -> int:
    """Kill, check, repeat; print the counts. Returns the exit status."""
    torch.set_num_threads(1)
    tic = time.perf_counter()
    scratch = Path(tempfile.mkdtemp(prefix="dagger_fault_injection_"))
    folder = Path(args.folder) if args.folder else scratch / "run"
    if folder.exists() and any(folder.iterdir()):
        raise SystemExit(f"--folder {str(folder)!r} is not empty: pass a new or empty folder.")
    command = [sys.executable, __file__, "--child", "--folder", str(folder), "--seed"]
    rng = np.random.default_rng(args.seed)
    killer = Killer(rng, [*command, str(args.seed)], scratch / "child_stderr.txt")
    tally, ledger = kill_repeatedly(killer, folder, args.kills, args.verbose)
    final = inspect_folder(folder)
    other = len(tally.problems) - tally.load_failures - len(ledger.lost)
    rows: list[tuple[str, object]] = [("kills", sum(tally.phases.values()))]
    rows += [(f"  killed during {phase}", tally.phases[phase]) for phase in PHASES]
    rows += [
        ("kills that left a temporary file", tally.left_temporaries),
        ("kills with the dataset a round ahead", ledger.dataset_ahead),
        ("'nothing to resume' restarts", tally.nothing_to_resume),
        ("files that failed to load", tally.load_failures),
        ("rounds lost", len(ledger.lost)),
        ("other problems (failed resumes, ...)", other),
        ("final rounds (one more after the kills)", final.model_round),
        ("final labels", final.labels_kept_by_resume),
        ("temporary files left in the folder", final.temporaries),
        ("run time s", f"{time.perf_counter() - tic:.1f}"),
    ]
    width = max(len(name) for name, _ in rows)
    print("\n".join(f"{name:<{width}}  {value}" for name, value in rows))
    for problem in tally.problems:
        print("PROBLEM:", problem)
    if tally.problems:
        print(f"folder kept for inspection: {folder}")
        return 1
    shutil.rmtree(scratch, ignore_errors=True)
    return 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kills", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--folder", help="checkpoint folder (default: a new one under /tmp)")
    parser.add_argument("--verbose", action="store_true", help="print a line per kill")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        run_child(Path(args.folder), args.seed)
    else:
        sys.exit(run_parent(args))


if __name__ == "__main__":
    main()
