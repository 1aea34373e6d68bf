"""Bad inputs to the envs and their frames (issue 19): each is refused or handled as the others do.

- headless MuJoCo: ``render_mode="human"`` without a display, and Gymnasium's ``check_env`` on a
  Fetch task (which tries ``"human"``), raise a Python error instead of GLFW aborting the process;
  ``MUJOCO_GL`` is chosen (EGL, else OSMesa) before MuJoCo is imported, so ``rgb_array`` frames
  work without setting it (in subprocesses: an abort must not kill pytest);
- number arguments of the wrong type or range are refused with the argument's name;
- Fetch refuses a NaN action, and a pickled or deep-copied Fetch env continues its episode;
- GridWorld refuses a step after its episode terminated, as the other tasks do;
- ``KartVecEnv`` is importable from ``dagger_gym.envs.kart`` without importing SB3 there;
- the frames are readable: titled panels and legends, no blank quarter, a readable size.
"""

from __future__ import annotations

import copy
import os
import pickle
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import dagger_gym  # noqa: F401  (registers the ids)

FETCH = "DaggerGym/FetchReach-v0"
HEADLESS_VARIABLES = ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL", "PYOPENGL_PLATFORM")


def run_headless(code: str) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in a fresh interpreter with no display and ``MUJOCO_GL`` unset."""
    environment = {k: v for k, v in os.environ.items() if k not in HEADLESS_VARIABLES}
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={**environment, "SDL_VIDEODRIVER": "dummy"},
        timeout=300,
    )


# --- MuJoCo without a display -------------------------------------------------------------------


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the headless case is Linux's")
def test_a_window_without_a_display_is_a_python_error_not_an_abort():
    from dagger_gym.envs.mujoco_gl import NO_DISPLAY

    code = (
        "import gymnasium as gym, dagger_gym\n"
        "from gymnasium.utils.env_checker import check_env\n"
        "for attempt in ('make', 'check_env'):\n"
        "    try:\n"
        "        if attempt == 'make':\n"
        f"            env = gym.make({FETCH!r}, render_mode='human')\n"
        "            env.reset(seed=0)\n"
        "        else:\n"
        f"            check_env(gym.make({FETCH!r}).unwrapped)\n"
        "        print(attempt, 'no error')\n"
        "    except Exception as error:\n"
        "        print(attempt, type(error).__name__, error)\n"
    )
    result = run_headless(code)
    assert result.returncode == 0, f"the process died ({result.returncode}): {result.stderr[-500:]}"
    lines = [line for line in result.stdout.splitlines() if line.startswith(("make", "check_env"))]
    assert lines == [f"make RuntimeError {NO_DISPLAY}", f"check_env RuntimeError {NO_DISPLAY}"]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the headless case is Linux's")
def test_an_offscreen_backend_is_chosen_before_mujoco_is_imported():
    code = (
        "import os\n"
        "import dagger_gym.envs.fetch.env\n"  # chooses MUJOCO_GL, then imports MuJoCo
        "print('backend', os.environ.get('MUJOCO_GL'))\n"
        "import gymnasium as gym\n"
        f"env = gym.make({FETCH!r}, render_mode='rgb_array')\n"
        "env.reset(seed=0)\n"
        "try:\n"
        "    print('frame', env.render().shape)\n"
        "except Exception as error:\n"
        "    print('error', type(error).__name__, error)\n"
        "env.close()\n"
    )
    result = run_headless(code)
    assert result.returncode == 0, result.stderr[-500:]
    backend = next(line for line in result.stdout.splitlines() if line.startswith("backend"))
    assert backend in ("backend egl", "backend osmesa")
    if backend == "backend egl":  # EGL was tried, and chosen because it works
        assert "frame (480, 480, 3)" in result.stdout


def test_the_backend_choice_respects_the_user_and_the_display():
    from dagger_gym.envs.mujoco_gl import choose_mujoco_gl, has_display

    def choose(environ, platform="linux", modules=(), egl=True):
        return choose_mujoco_gl(
            environ, platform=platform, modules=dict.fromkeys(modules), egl_probe=lambda: egl
        )

    environ: dict[str, str] = {}
    assert choose(environ) == "egl" and environ == {"MUJOCO_GL": "egl"}
    environ = {}
    assert choose(environ, egl=False) == "osmesa" and environ["MUJOCO_GL"] == "osmesa"
    for untouched in (
        {"MUJOCO_GL": "glfw"},  # the user's choice
        {"DISPLAY": ":0"},  # a display: GLFW works
        {"WAYLAND_DISPLAY": "wayland-0"},
    ):
        environ = dict(untouched)
        assert choose(environ) is None and environ == untouched
    environ = {}
    assert choose(environ, modules=["mujoco"]) is None and environ == {}  # too late
    assert choose(environ, platform="darwin") is None and environ == {}
    environ = {"PYOPENGL_PLATFORM": "osmesa"}  # PyOpenGL's platform, which MuJoCo must match
    assert choose(environ) == "osmesa"
    assert has_display({"DISPLAY": ":1"}) and not has_display({})


def test_a_window_is_refused_only_without_a_display():
    from dagger_gym.envs.mujoco_gl import check_window

    with pytest.raises(RuntimeError, match="needs a display.*rgb_array.*xvfb"):
        check_window("human", {}, platform="linux")
    check_window("human", {"DISPLAY": ":0"}, platform="linux")
    check_window("human", {}, platform="darwin")
    check_window("rgb_array", {}, platform="linux")
    check_window(None, {}, platform="linux")


# --- Number arguments ---------------------------------------------------------------------------

KART = "DaggerGym/Kart-v0"


@pytest.mark.parametrize(
    ("env_id", "kwargs", "name"),
    [
        (KART, {"track_seed": "a"}, "track_seed"),
        (KART, {"track_seed": -1}, "track_seed"),
        (KART, {"max_steps": "a"}, "max_steps"),
        (KART, {"max_steps": 2.5}, "max_steps"),
        (KART, {"track_length": "a"}, "track_length"),
        (KART, {"road_width": "a"}, "road_width"),
        (KART, {"min_bend_radius": "a"}, "min_bend_radius"),
        (KART, {"speed": "a"}, "speed"),
        (KART, {"speed": 0}, "speed"),
        (KART, {"period": float("nan")}, "period"),
        (KART, {"min_turn_radius": -1.0}, "min_turn_radius"),
        (KART, {"start_offset": "a"}, "start_offset"),
        (KART, {"start_heading_noise": float("nan")}, "start_heading_noise"),
        (KART, {"respawn_distance": float("nan")}, "respawn_distance"),
        (KART, {"lookahead": float("inf")}, "lookahead"),
        (KART, {"image_size": 25}, "image_size"),
        (KART, {"grayscale": "yes"}, "grayscale"),
        ("DaggerGym/GridWorld-v0", {"slip": "a"}, "slip"),
        ("DaggerGym/Highway-v0", {"vehicles_density": "a"}, "vehicles_density"),
        ("DaggerGym/Highway-v0", {"duration": float("inf")}, "duration"),
    ],
)
def test_a_bad_number_argument_is_named(env_id, kwargs, name):
    with pytest.raises(ValueError) as caught:
        gym.make(env_id, **kwargs)
    # gymnasium.make appends "was raised from the environment creator ... with kwargs (...)",
    # which names every argument: only the env's own message counts.
    own = str(caught.value).split(" was raised from the environment creator")[0]
    assert own.startswith(f"{name} "), own
    assert "must be" in own or " is " in own, own


# --- Fetch: NaN actions, pickle and deepcopy ----------------------------------------------------


def test_fetch_refuses_an_action_that_is_not_four_finite_numbers():
    env = gym.make(FETCH).unwrapped
    env.reset(seed=0)
    for action in (np.full(4, np.nan), np.array([0.0, np.inf, 0.0, 0.0]), np.zeros(3), "left"):
        with pytest.raises(ValueError, match="4 finite numbers"):
            env.step(action)
    before = env.get_state()["kinematics"][2].copy()
    env.step(np.zeros(4, np.float32))  # the refusals left the episode as it was
    assert np.abs(env.get_state()["kinematics"][2] - before).max() < 0.05


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_copied_fetch_env_continues_its_episode(how):
    env = gym.make("DaggerGym/FetchPush-v0", max_steps=12)
    env.reset(seed=3)
    for _ in range(4):
        env.step(env.unwrapped.expert_action())
    twin = copy.deepcopy(env) if how == "deepcopy" else pickle.loads(pickle.dumps(env))
    assert twin.unwrapped.max_steps == 12
    for step in range(5, 13):
        action = env.unwrapped.expert_action()
        np.testing.assert_array_equal(action, twin.unwrapped.expert_action())
        first, second = env.step(action), twin.step(action)
        for key in first[0]:
            np.testing.assert_array_equal(first[0][key], second[0][key])
        assert first[1:4] == second[1:4] and second[3] == (step == 12)  # truncated at 12


# --- GridWorld after its episode's end ----------------------------------------------------------


def test_gridworld_refuses_a_step_after_termination_as_the_other_tasks_do():
    env = gym.make("DaggerGym/GridWorld-v0", rows=1, columns=2, slip=0.0)
    env.reset(seed=0)
    assert env.step(1)[2] is True  # into the goal
    snapshot = env.unwrapped.get_state()
    with pytest.raises(RuntimeError, match=r"call reset\(\)"):
        env.step(0)
    env.reset()
    assert env.step(1)[:3] == (1, -1.0, True)  # a new episode runs
    env.reset()
    env.unwrapped.set_state(snapshot)  # a snapshot taken after the end restores the end
    with pytest.raises(RuntimeError, match="terminated"):
        env.step(0)


# --- KartVecEnv's import path -------------------------------------------------------------------


def test_kart_vec_env_is_exported_by_the_kart_package_lazily():
    from dagger_gym.envs import kart
    from dagger_gym.envs.kart import KartVecEnv, KartVectorEnv, vector

    assert KartVecEnv is vector.KartVecEnv and KartVectorEnv is vector.KartVectorEnv
    assert {"KartVecEnv", "KartVectorEnv"} <= set(kart.__all__) & set(dir(kart))
    with pytest.raises(AttributeError, match="no attribute 'KartVec'"):
        kart.KartVec  # noqa: B018
    assert KartVecEnv.make(2).num_envs == 2
    code = "import sys, dagger_gym.envs.kart\nprint('stable_baselines3' in sys.modules)\n"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-500:]
    assert result.stdout == "False\n", "importing the kart package must not import SB3 (2 s)"


# --- Readable frames ----------------------------------------------------------------------------


QUADROTOR_IDS = ("DaggerGym/QuadrotorHover-v0", "DaggerGym/QuadrotorWaypoints-v0")


def _frame(env_id: str, steps: int = 5, **kwargs) -> np.ndarray:
    env = gym.make(env_id, render_mode="rgb_array", **kwargs)
    env.reset(seed=0)
    for _ in range(steps):
        env.step(env.unwrapped.expert_action())
    return env.render()


def _ink(region: np.ndarray, dark: bool = True) -> int:
    """Pixels of text in ``region``: dark grey on light, or light grey on dark."""
    region = region.astype(int)
    grey = region.max(axis=-1) - region.min(axis=-1) < 25
    shade = region.max(axis=-1) < 130 if dark else region.min(axis=-1) > 150
    return int((grey & shade).sum())


@pytest.mark.parametrize("env_id", QUADROTOR_IDS)
def test_quadrotor_frames_have_no_blank_quarter(env_id):
    frame = _frame(env_id)
    assert np.all(frame == 255, axis=-1).mean() < 0.01  # the side view's white gap is gone
    height, width = frame.shape[:2]
    for rows in (slice(0, height // 2), slice(height // 2, height)):
        for cols in (slice(0, width // 2), slice(width // 2, width)):
            assert len(np.unique(frame[rows, cols].reshape(-1, 3), axis=0)) >= 3  # not blank
    assert _ink(frame[:20, : width // 2]) > 50  # the top view's title
    assert _ink(frame[:20, width // 2 :]) > 50  # the side view's
    assert _ink(frame[height // 2 :, width // 2 :]) > 300  # the legend and the status lines


@pytest.mark.parametrize("env_id", ["DaggerGym/GridWorld-v0", "DaggerGym/RiverSwim-v0"])
def test_mdp_frames_are_large_and_have_a_legend(env_id):
    frame = _frame(env_id, steps=2)
    env = gym.make(env_id).unwrapped
    rows = env.layout[0] * env.cell_pixels
    assert env.cell_pixels >= 48 and frame.shape[1] >= 256
    assert frame.shape[0] > rows + 30 and _ink(frame[rows:]) > 100  # the legend and the rules
    assert _ink(frame[:rows]) > 50  # numbered and named cells


def test_helicopter_panels_are_titled_and_the_legend_names_each_colour():
    from dagger_gym.envs.helicopter import render

    frame = _frame("DaggerGym/HelicopterFunnel-v0", steps=20)
    titles = frame[: render.PANEL_TOP]
    assert _ink(titles[:, : render.PANEL]) > 100 and _ink(titles[:, render.PANEL :]) > 100
    footer = frame[render.PANEL_TOP + render.PANEL :]
    for colour in (render.TARGET_PATH, render.TARGET_NOW, render.TRAIL, render.BODY):
        assert np.all(footer == colour, axis=-1).sum() >= 25, colour  # a legend swatch each
    assert _ink(footer) > 200  # the legend's words, the grid's spacing and the step


def test_kart_frame_labels_the_camera_and_counts_the_falls():
    from dagger_gym.envs.kart import KartEnv
    from dagger_gym.envs.kart.render import FALL, PAD, TITLE, VIEW_SCALE

    env = KartEnv(render_mode="rgb_array", max_steps=40)
    env.reset(seed=0)
    race = env.race
    renderer_frame = env.render()
    renderer = env._renderer
    falls = renderer.frame(race.positions[0], race.headings[0], race.observe()[0], 3, 0.5)
    left = renderer.overview.shape[1]
    below = TITLE + PAD + 19 * VIEW_SCALE
    assert _ink(renderer_frame[:TITLE, left:], dark=False) > 50  # the camera's title
    assert _ink(falls[below:, left:], dark=False) > 200  # the count, the lap, the legend
    assert np.all(falls[below:, left:] == FALL, axis=-1).sum() == 3 * 4 * PAD  # 3 ticks
    difference = np.any(falls != renderer_frame, axis=-1)[below:, left:]
    assert difference.sum() > 3 * 4 * PAD  # "3" where "0" was, and "50%" written too


def test_platformer_progress_bar_is_labelled():
    env = gym.make("DaggerGym/Platformer-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    label = frame[:18, :110].astype(int)
    assert (label.max(axis=-1) < 120).sum() > 30  # "to the flag 0%" (dark) before the bar
