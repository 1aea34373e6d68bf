"""The human expert (keys, window, headless scripts), HG-DAgger, and ``dagger-gym play``."""

from __future__ import annotations

import os
import re

os.environ["SDL_VIDEODRIVER"] = "dummy"  # before pygame starts: no window pops up in tests
os.environ["SDL_AUDIODRIVER"] = "dummy"

import gymnasium as gym
import numpy as np
import pytest
import yaml
from support import RecordActions, run_cli

from dagger_gym.data import AggregatedDataset
from dagger_gym.experts import (
    CallableExpert,
    ExpertError,
    HumanExpert,
    HumanInput,
    KeyMap,
    ScriptedKeySource,
)
from dagger_gym.trainers import ALGOS, HGDAgger
from dagger_gym.trainers.algorithms.hg_dagger import action_discrepancy
from dagger_gym.wrappers import QueryExpert

pytest.importorskip("pygame")

STEERING = gym.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)  # the kart's action space


def held(*keys: str, axes: tuple[float, ...] = ()) -> HumanInput:
    return HumanInput(frozenset(keys), axes)


def test_default_keys_steer_a_box_to_its_bounds_and_a_gamepad_proportionally():
    steer = KeyMap.for_space(STEERING)
    assert steer(held()).tolist() == [0.0]
    assert steer(held("left")).tolist() == [-1.0]
    assert steer(held("right")).tolist() == [1.0]
    assert steer(held("left", "right")).tolist() == [0.0]
    assert steer(held(axes=(0.5, 0.0))).tolist() == [0.5]
    assert steer(held("left")).dtype == np.float32
    torque = KeyMap.for_space(gym.make("Pendulum-v1").action_space)
    assert torque(held("right")).tolist() == [2.0] and torque(held("left")).tolist() == [-2.0]


def test_default_keys_of_discrete_and_platformer_buttons():
    cartpole = KeyMap.for_space(gym.spaces.Discrete(2))
    assert [int(cartpole(held(k))) for k in ("left", "right", "1")] == [0, 1, 1]
    mountain_car = KeyMap.for_space(gym.spaces.Discrete(3))
    assert [int(mountain_car(held(*k))) for k in ((), ("left",), ("right",))] == [1, 0, 2]
    assert int(KeyMap.for_space(gym.spaces.Discrete(6))(held("4"))) == 4
    buttons = KeyMap.for_space(gym.spaces.MultiBinary(4))  # left, right, jump, speed
    assert buttons(held("right", "z", "x")).tolist() == [0, 1, 1, 1]
    assert buttons(held("left", "up")).tolist() == [1, 0, 1, 0]
    assert buttons(held()).tolist() == [0, 0, 0, 0]
    with pytest.raises(TypeError, match="key_map=KeyMap"):
        KeyMap.for_space(gym.spaces.MultiDiscrete([3, 3]))


def test_a_key_script_repeats_skips_comments_and_ends_with_nothing_held(tmp_path):
    path = tmp_path / "keys.txt"
    path.write_text("# warm up\n2: right\n\n-\nspace, left  # take over\n")
    source = ScriptedKeySource.from_file(path)
    polls = [source.poll().keys for _ in range(6)]
    assert polls == [{"right"}, {"right"}, set(), {"space", "left"}, set(), set()]
    with pytest.raises(ValueError, match="Line 2 of .*'x3'"):
        ScriptedKeySource.parse("right\nx3: left\n")


def test_a_mistyped_key_in_a_script_is_named_with_the_closest_key():
    with pytest.raises(ValueError, match="'rigth' does nothing.*Did you mean 'right'"):
        HumanExpert(STEERING, ScriptedKeySource([["rigth"]]))


def test_the_human_labels_the_rendered_frame_takes_over_and_quits_headless(tmp_path):
    script = ScriptedKeySource([["right"], ["space", "left"], [], ["escape"]])
    human = HumanExpert(gym.make("Pendulum-v1").action_space, script, rate=0)
    env = QueryExpert(gym.make("Pendulum-v1", render_mode="rgb_array"), human)
    _, info = env.reset(seed=0)
    assert info["expert_action"].tolist() == [2.0] and not human.intervening
    labels, gates = [], []
    for _ in range(3):
        info = env.step(np.zeros(1, dtype=np.float32))[-1]
        labels.append(info["expert_action"].tolist())
        gates.append(human.intervening)
    assert labels == [[-2.0], [0.0], [0.0]] and gates == [True, False, False]
    assert human.stop_requested and human.labels_given == 4
    human.screenshot(tmp_path / "window.png")
    import pygame

    shot = pygame.surfarray.array3d(pygame.image.load(str(tmp_path / "window.png")))
    assert shot.shape[0] >= 600 and shot.std() > 10  # scaled up, and not a blank surface
    human.close()


def test_the_human_needs_rgb_array_frames_and_one_env():
    human = HumanExpert(STEERING, ScriptedKeySource([]), rate=0)
    env = gym.make("MountainCarContinuous-v0")  # no render_mode
    with pytest.raises(ExpertError, match="render_mode='rgb_array'"):
        human.label(env.reset(seed=0)[0], env)
    with pytest.raises(ExpertError, match="n_envs=1"):
        human.label_batch(np.zeros((2, 2), dtype=np.float32))
    with pytest.raises(ValueError, match="rate"):
        HumanExpert(STEERING, rate=-1)


def test_action_discrepancy_in_half_ranges_and_differing_components():
    pendulum = gym.spaces.Box(-2.0, 2.0, (1,))
    gaps = action_discrepancy(pendulum, np.array([[2.0], [0.5]]), np.array([[-2.0], [0.0]]))
    np.testing.assert_allclose(gaps, [2.0, 0.25])
    assert action_discrepancy(
        gym.spaces.Discrete(2), np.array([0, 1]), np.array([1, 1])
    ).tolist() == [1, 0]
    buttons = gym.spaces.MultiBinary(4)
    gaps = action_discrepancy(buttons, np.array([[1, 0, 1, 0]]), np.array([[0, 0, 1, 1]]))
    assert gaps.tolist() == [2.0]


def hg_pendulum(human: HumanExpert, **kwargs) -> tuple[HGDAgger, RecordActions]:
    # Pendulum's episodes last 200 steps: poll k of the script is the state of env step k.
    env = RecordActions(gym.make("Pendulum-v1", render_mode="rgb_array"))
    model = HGDAgger(
        "MlpPolicy",
        env,
        expert=human,
        first_round="learner",
        n_eval_episodes=0,
        learner_kwargs={"gradient_steps": 2},
        seed=0,
        **kwargs,
    )
    return model, env


def test_hg_dagger_aggregates_exactly_the_steps_the_human_took_over():
    takeovers = {3: "left", 4: "left", 5: "right", 11: "left", 27: "right", 28: "right"}
    script = [["space", takeovers[k]] if k in takeovers else ["right"] for k in range(41)]
    human = HumanExpert(gym.make("Pendulum-v1").action_space, ScriptedKeySource(script), rate=0)
    model, env = hg_pendulum(human, steps_per_round=20)
    model.learn(40)
    data = model.dataset
    assert len(data) == len(takeovers)  # the "right" held elsewhere is never aggregated
    assert data.steps.tolist() == sorted(takeovers)
    assert data.rounds.tolist() == [1, 1, 1, 1, 2, 2]
    expected = [[2.0] if takeovers[k] == "right" else [-2.0] for k in sorted(takeovers)]
    assert data.actions.tolist() == expected
    executed = np.array(env.executed)[:, 0]
    assert [float(executed[k]) for k in sorted(takeovers)] == [a[0] for a in expected]
    learner_steps = [k for k in range(40) if k not in takeovers]
    assert not np.isin(executed[learner_steps], [2.0, -2.0]).all()  # the learner drove there
    assert [r["takeover_labels"] for r in model.round_history] == [4, 2]


def test_hg_dagger_round_one_is_the_humans_demonstration():
    script = [["left"]] * 10 + [["space", "right"]] * 2
    human = HumanExpert(gym.make("Pendulum-v1").action_space, ScriptedKeySource(script), rate=0)
    model, env = hg_pendulum(human, steps_per_round=10)
    model.first_round = "expert"
    model.learn(20)
    assert model.dataset.steps.tolist() == [*range(10), 10, 11]
    assert model.dataset.actions[:10, 0].tolist() == [-2.0] * 10
    assert np.array(env.executed)[:10, 0].tolist() == [-2.0] * 10


def test_a_round_without_takeover_lasts_until_the_first_one():
    script = [["space", "right"] if k == 15 else [] for k in range(31)]
    human = HumanExpert(gym.make("Pendulum-v1").action_space, ScriptedKeySource(script), rate=0)
    model, _ = hg_pendulum(human, steps_per_round=10)
    model.learn(30)
    assert model.dataset.steps.tolist() == [15]
    assert [r["timesteps"] for r in model.round_history] == [16]  # round 2 found no takeover


def test_hg_dagger_without_a_human_gates_by_discrepancy(cartpole_expert):
    masks = []

    def gate(obs, labels, learner_actions):
        mask = labels != learner_actions
        masks.append(mask.copy())
        return mask

    settings = {"n_eval_episodes": 0, "seed": 1, "learner_kwargs": {"gradient_steps": 2}}
    model = HGDAgger(
        "MlpPolicy",
        "CartPole-v1",
        expert=cartpole_expert,
        gate=gate,
        steps_per_round=30,
        **settings,
    )
    model.learn(90)
    assert len(model.dataset) == 30 + int(np.sum(masks))  # round 1: BC; then the gate's picks
    assert len(masks) == 60 and 0 < np.sum(masks) < 60
    with pytest.raises(ValueError, match="gate='expert' needs an expert"):
        HGDAgger("MlpPolicy", "CartPole-v1", gate="expert", first_round="learner").learn(10)
    with pytest.raises(ValueError, match="threshold"):
        HGDAgger("MlpPolicy", "CartPole-v1", gate="big")
    always_right = CallableExpert(lambda obs: np.ones(len(obs), np.int64), gym.spaces.Discrete(2))
    env = RecordActions(gym.make("CartPole-v1"))
    threshold = HGDAgger(
        "MlpPolicy", env, expert=always_right, gate=0.5, first_round="learner", **settings
    )
    threshold.learn(40)
    # Where the learner pushed left the expert took over: every executed action is "right".
    assert (threshold.dataset.actions == 1).all() and np.all(np.array(env.executed) == 1)


def play(tmp_path, monkeypatch, *args: str, hyperparams: tuple[str, ...] = ()):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")
    fast = ["--rate", "0", "--verbose", "0", "--log-folder", str(tmp_path)]
    given = {item.split("=", 1)[0] for item in hyperparams}
    settings = [s for s in ("n_eval_episodes=1", "learner_kwargs={gradient_steps: 5}")
                if s.split("=", 1)[0] not in given]  # fmt: skip
    return run_cli("play", *args, *fast, "--hyperparams", *settings, *hyperparams)


def test_play_dagger_on_cartpole_writes_the_run_folder(tmp_path, monkeypatch):
    script = tmp_path / "keys.txt"
    script.write_text("7: right\n7: left\n7: right\n7: left\n7: right\n7: left\n")
    result = play(tmp_path, monkeypatch, "--env", "CartPole-v1", "--algo", "dagger",
                  "--rounds", "2", "--steps-per-round", "20", "--keys-script", str(script),
                  "--screenshot", str(tmp_path / "shot.png"))  # fmt: skip
    assert result.returncode == 0, result.stderr
    run = tmp_path / "dagger" / "CartPole-v1_1"
    for name in ("model.zip", "dataset.npz", "config.yml", "command.txt", "progress.csv"):
        assert (run / name).is_file(), name
    config = yaml.safe_load((run / "config.yml").read_text())
    assert config["expert"] == "human" and config["steps_per_round"] == 20
    assert "render_mode" not in (config.get("env_kwargs") or {})
    data = AggregatedDataset.load(run / "dataset.npz")
    assert len(data) == 40 and data.rounds.tolist() == [1] * 20 + [2] * 20
    assert set(data.actions.tolist()) == {0, 1}  # the script's left and right, as labels
    assert (tmp_path / "shot.png").read_bytes()[:4] == b"\x89PNG"
    assert ALGOS["dagger"].load(run / "model.zip").predict(np.zeros(4, np.float32))[0] in (0, 1)


def test_play_without_evaluation_saves_the_session_and_says_why_there_is_no_curve(
    tmp_path, monkeypatch
):
    script = tmp_path / "keys.txt"
    script.write_text("20: right\n")
    result = play(tmp_path, monkeypatch, "--env", "CartPole-v1", "--algo", "dagger",
                  "--rounds", "1", "--steps-per-round", "20", "--keys-script", str(script),
                  hyperparams=("n_eval_episodes=0",))  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    assert "No learning_curve.png: the run logged no eval/mean_reward" in result.stdout
    run = tmp_path / "dagger" / "CartPole-v1_1"
    assert len(AggregatedDataset.load(run / "dataset.npz")) == 20
    assert not (run / "learning_curve.png").exists()


def test_play_hg_dagger_aggregates_only_takeovers(tmp_path, monkeypatch):
    script = tmp_path / "keys.txt"
    script.write_text("5: right\n3: space left\n20: right\n2: space right\n")
    result = play(tmp_path, monkeypatch, "--env", "Pendulum-v1", "--algo", "hg-dagger",
                  "--rounds", "2", "--steps-per-round", "15", "--keys-script", str(script),
                  hyperparams=("first_round=learner",))  # fmt: skip
    assert result.returncode == 0, result.stderr
    data = AggregatedDataset.load(tmp_path / "hg-dagger" / "Pendulum-v1_1" / "dataset.npz")
    assert data.steps.tolist() == [5, 6, 7, 28, 29]
    assert data.actions[:, 0].tolist() == [-2.0, -2.0, -2.0, 2.0, 2.0]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--algo", "searn"], "cannot run 'searn' with a human expert"),
        (["--algo", "hg-daggr"], "Did you mean 'hg-dagger'"),
        (["--keys-script", "KEYS"], "'lefft' does nothing.*Did you mean 'left'"),
    ],
)
def test_play_mistakes_are_one_line_errors(tmp_path, monkeypatch, args, message):
    keys = tmp_path / "keys.txt"
    keys.write_text("lefft\n")
    args = [str(keys) if a == "KEYS" else a for a in args]
    result = play(tmp_path, monkeypatch, "--env", "CartPole-v1", *args)
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
    assert re.search(message, result.stderr), result.stderr
