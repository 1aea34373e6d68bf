"""A human as the expert of the robot-gated trainers: ``dagger-gym play``, the window, headless."""

from __future__ import annotations

import csv
import os
import re

os.environ["SDL_VIDEODRIVER"] = "dummy"  # before pygame starts: no window pops up in tests
os.environ["SDL_AUDIODRIVER"] = "dummy"

import gymnasium as gym
import numpy as np
import pytest
from support import run_cli

from dagger_gym.data import AggregatedDataset
from dagger_gym.experts import HumanExpert, ScriptedKeySource
from dagger_gym.play import PLAYABLE
from dagger_gym.trainers import ThriftyDAgger
from dagger_gym.wrappers import QueryExpert

pytest.importorskip("pygame")

ROUNDS, STEPS = 3, 50
SCRIPT = "3: left\n3: right\n" * 100  # more polls than any run asks for
FAST = {
    # Small refits, and gates that fire on some states but not all of them (CartPole, seed 0).
    "safe-dagger": ("classifier_steps=20", "learner_kwargs={gradient_steps: 5}"),
    "lazy-dagger": ("classifier_steps=20", "learner_kwargs={gradient_steps: 5}"),
    "thrifty-dagger": (
        "critic_steps=20",
        "novelty_threshold=0.02",
        "learner_kwargs={gradient_steps: 50}",
    ),
    "ensemble-dagger": ("learner_kwargs={gradient_steps: 5}",),
}
ON_DEMAND = ("safe-dagger", "lazy-dagger", "thrifty-dagger")


def play(tmp_path, monkeypatch, algo: str, *args: str):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")
    script = tmp_path / "keys.txt"
    script.write_text(SCRIPT)
    result = run_cli(
        "play", "--env", "CartPole-v1", "--algo", algo, "--rounds", str(ROUNDS),
        "--steps-per-round", str(STEPS), "--rate", "0", "--keys-script", str(script),
        "--verbose", "0", "--log-folder", str(tmp_path), *args,
        "--hyperparams", "n_eval_episodes=1", *FAST[algo],
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    return result, tmp_path / algo / "CartPole-v1_1"


def told(stdout: str) -> tuple[int, int]:
    """The human's labels and the frames watched, from play's last line."""
    match = re.search(r"(\d+) human labels(?: for (\d+) frames watched)?", stdout)
    assert match is not None, stdout
    return int(match.group(1)), int(match.group(2) or 0)


def env_steps(run) -> list[int]:
    with open(run / "progress.csv", newline="") as handle:
        return [int(float(row["time/total_timesteps"])) for row in csv.DictReader(handle)]


@pytest.mark.parametrize(
    "algo", ["safe-dagger", "lazy-dagger", "thrifty-dagger", "ensemble-dagger"]
)
def test_play_a_gated_trainer_headless(tmp_path, monkeypatch, algo):
    assert algo in PLAYABLE
    shot = tmp_path / "shot.png"
    result, run = play(tmp_path, monkeypatch, algo, "--screenshot", str(shot))
    assert (run / "model.zip").is_file() and (run / "dataset.npz").is_file()
    assert shot.read_bytes()[:4] == b"\x89PNG"  # the window as it was at the end
    data = AggregatedDataset.load(run / "dataset.npz")
    labels, watched = told(result.stdout)
    steps = env_steps(run)
    assert len(steps) == ROUNDS and set(data.rounds.tolist()) == {1, 2, 3}
    assert int(np.sum(data.rounds == 1)) == STEPS  # round 1: the human's demonstrations
    later = int(np.sum(data.rounds > 1))
    if algo in ON_DEMAND:
        # Asked only where the gate fired: every label the human gave is a row of D, and
        # after round 1 fewer labels than steps; the window showed every frame meanwhile.
        assert labels == len(data)
        assert 0 < later < steps[-1] - steps[0]
        assert watched >= steps[-1] > labels
    else:  # EnsembleDAgger labels every frame (and the terminal ones D does not keep)
        assert len(data) == steps[-1] == ROUNDS * STEPS and labels >= len(data)
        assert watched == 0


def test_the_trainer_counts_every_label_the_human_gave():
    steps = [["left"]] * 3 + [["right"]] * 3
    space = gym.make("CartPole-v1").action_space
    human = HumanExpert(space, ScriptedKeySource(steps * 50), rate=0, show_window=False)
    model = ThriftyDAgger(
        "MlpPolicy",
        "CartPole-v1",
        expert=human,
        n_envs=1,
        steps_per_round=50,
        n_eval_episodes=0,
        novelty_threshold=0.02,
        critic_steps=20,
        learner_kwargs={"gradient_steps": 50},
        seed=0,
    )
    model.learn(150)
    assert human.labels_given == model.query_account.labels_total == len(model.dataset)
    assert 50 < human.labels_given < 150  # round 1's 50, then only where the gate fired
    assert human.frames_watched == 0  # no window: watching shows nothing


def test_the_window_says_who_drives_and_why_the_learner_asked(tmp_path):
    import pygame

    space = gym.make("CartPole-v1").action_space
    human = HumanExpert(space, ScriptedKeySource([["right"], ["left"]]), rate=0, caption="c")
    env = QueryExpert(gym.make("CartPole-v1", render_mode="rgb_array"), human, on_demand=True)
    env.reset(seed=0)  # watched: the robot drives, no key is read
    assert human.frames_watched == 1 and human.labels_given == 0
    assert "robot driving" in human._watch_status()[1]
    env.step(0)
    human.takeover_reason = "novelty + risk"  # as a gated trainer sets it
    assert env.query_expert()["expert_action"] == 1 and human.labels_given == 1
    status = human._status()
    assert status[1].startswith("TAKE OVER: novelty + risk (the learner asked)")
    assert "control returns once the learner would act as you do" in status[2]
    human.screenshot(tmp_path / "takeover.png")
    picture = pygame.surfarray.array3d(pygame.image.load(str(tmp_path / "takeover.png")))
    band = picture[:, -41:-23]  # the second of three status lines: red behind the text
    assert np.mean(band[..., 0]) > 120 and np.mean(band[..., 2]) < 80
    human.takeover_reason = None
    assert not any("TAKE OVER" in line for line in human._status())
    env.step(1)
    assert human.frames_watched == 3 and human.labels_given == 1
    human.close()
