"""The platformer ``DaggerGym/Platformer-v0``: API, physics, features, cloning, expert, render."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from dagger_gym.envs.platformer import PlatformerEnv, registration
from dagger_gym.envs.platformer.features import (
    CHANNELS,
    ENEMY_FEATURES,
    FeatureMaker,
    enemy_bits,
    observation_size,
)
from dagger_gym.envs.platformer.physics import (
    DEAD,
    DONE,
    FINISHED,
    JUMP,
    ON_GROUND,
    RIGHT,
    SPEED,
    advance,
    initial_state,
)
from dagger_gym.envs.platformer.planner import BeamPlanner
from dagger_gym.envs.platformer.stage import (
    BLOCK,
    ENEMY_W,
    GROUND,
    N_ROWS,
    TILE,
    Enemy,
    build_stage,
    generate_stage,
)

registration.register()
ENV_ID = "DaggerGym/Platformer-v0"
SHORT = {"stage_length": 640}  # 40 tiles: a few obstacles


def _flat_stage(n_cols: int = 40, gaps: tuple[int, ...] = (), enemies: tuple[Enemy, ...] = ()):
    tiles = np.zeros((N_ROWS, n_cols), dtype=np.uint8)
    tiles[:2] = GROUND
    tiles[:2, list(gaps)] = 0
    return build_stage(tiles, list(enemies), goal_col=n_cols - 4)


def _run(stage, buttons: int, decisions: int):
    state = initial_state(stage)
    for _ in range(decisions):
        state = advance(state, buttons, stage)
        if state[6] & DONE:
            break
    return state


def test_env_passes_the_gymnasium_and_sb3_checkers():
    env = gym.make(ENV_ID, **SHORT).unwrapped
    gymnasium_check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=False)
    assert env.observation_space.shape == (observation_size(11),)
    assert env.action_space == gym.spaces.MultiBinary(4)


def test_the_registered_horizon_is_the_envs_own():
    env = gym.make(ENV_ID)
    assert env.spec.max_episode_steps == env.unwrapped.max_steps == 300


def test_same_seed_same_stages_and_trajectories():
    def trajectory(seed: int):
        env = gym.make(ENV_ID, **SHORT)
        env.action_space.seed(seed)
        obs, info = env.reset(seed=seed)
        out = [(obs, info["stage_seed"])]
        for _ in range(40):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            out.append((obs, reward, terminated, truncated, info["distance"]))
            if terminated or truncated:
                obs, info = env.reset()
                out.append((obs, info["stage_seed"]))
        return out

    first, second, other = trajectory(5), trajectory(5), trajectory(6)
    assert len(first) == len(second)
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:] == b[1:]
    assert first[0][1] != other[0][1], "another seed should draw another stage"


def test_restored_state_replays_the_same_future_and_labels():
    env = gym.make(ENV_ID, **SHORT).unwrapped
    env.reset(seed=1)
    for _ in range(3):
        env.step(env.expert_action())
    state = env.get_state()
    actions = np.random.default_rng(0).integers(0, 2, size=(12, 4)).astype(np.int8)

    def replay(target):
        out = []
        for action in actions:
            label = target.expert_action()
            obs, reward, terminated, truncated, info = target.step(action)
            out.append((label, obs, reward, terminated, truncated, info["distance"]))
            if terminated or truncated:
                break
        return out

    first = replay(env)
    env.set_state(state)
    fresh = gym.make(ENV_ID, **SHORT).unwrapped
    fresh.reset(seed=99)  # another stage: set_state must bring the snapshot's stage back
    fresh.set_state(state)
    for run in (replay(env), replay(fresh)):
        assert len(run) == len(first)
        for a, b in zip(first, run, strict=True):
            np.testing.assert_array_equal(a[0], b[0])
            np.testing.assert_array_equal(a[1], b[1])
            assert a[2:] == b[2:]


def test_a_pit_kills_and_a_jump_clears_it():
    stage = _flat_stage(gaps=(10, 11))
    walked = _run(stage, RIGHT, 40)
    assert walked[6] & DEAD and walked[1] < 0, "walking into a pit should fall and die"
    planner = BeamPlanner(stage)
    state = initial_state(stage)
    for _ in range(60):
        state = advance(state, planner.act(state), stage)
        if state[6] & DONE:
            break
    assert state[6] & FINISHED, "the planner should jump the pit and reach the goal"


def _first_jump(stage, slack: int) -> tuple[int, tuple]:
    planner = BeamPlanner(stage, depth=6, beam_width=4, slack=slack)
    state = initial_state(stage)
    for decision in range(60):
        buttons = planner.act(state)
        if buttons & JUMP and state[6] & ON_GROUND:
            return decision, state
        state = advance(state, buttons, stage)
    raise AssertionError("the planner never jumped")


def test_slack_jumps_before_the_last_moment():
    stage = _flat_stage(gaps=(14, 15, 16))
    plain, _ = _first_jump(stage, slack=0)
    early, state = _first_jump(stage, slack=1)
    assert early < plain, "with slack the planner should not wait for the last decision"
    late = advance(state, RIGHT | SPEED, stage)  # a learner one decision late still clears it
    planner = BeamPlanner(stage, slack=0)
    for _ in range(40):
        late = advance(late, planner.act(late), stage)
        if late[6] & DONE:
            break
    assert late[6] & FINISHED, "one decision after the slack planner's jump should still clear"
    with pytest.raises(ValueError, match="slack"):
        BeamPlanner(stage, slack=-1)


def test_enemy_contact_kills_and_a_stomp_kills_the_enemy():
    enemy = Enemy(x_min=10 * TILE, x_max=10 * TILE, y=2 * TILE, phase=0, speed=0)
    stage = _flat_stage(enemies=(enemy,))
    walked = _run(stage, RIGHT, 40)
    assert walked[6] & DEAD and walked[1] >= 0, "walking into an enemy should kill"
    above = (10 * TILE + (ENEMY_W - 12 * 16) // 2, 5 * TILE, 0, 0, 0, 1, 0)  # falling onto it
    state = advance(advance(above, 0, stage), 0, stage)
    assert not state[6] & DEAD and state[5] == 0, "landing on an enemy should stomp it"


def test_walls_stop_the_player_and_jumps_need_a_fresh_press():
    tiles = np.zeros((N_ROWS, 30), dtype=np.uint8)
    tiles[:2] = GROUND
    tiles[2:8, 8] = BLOCK  # a wall too high to jump
    stage = build_stage(tiles, [], goal_col=26)
    state = _run(stage, RIGHT | SPEED, 30)
    assert state[0] == 8 * TILE - 12 * 16 and not state[6] & DONE
    held = initial_state(stage)
    heights = []
    for _ in range(15):
        held = advance(held, JUMP, stage)
        heights.append(held[1])
    assert max(heights) > 3 * TILE, "holding jump should jump more than a tile"
    assert heights[-1] == 2 * TILE and held[6] & ON_GROUND, "and land without jumping again"


def test_observation_shows_ground_actions_and_state():
    env = gym.make(ENV_ID, **SHORT, grid_size=7).unwrapped
    env.reset(seed=0, options={"stage_seed": 3})
    obs, *_ = env.step(np.array([0, 1, 0, 1], dtype=np.int8))
    n_grid = len(CHANNELS) * 49
    frame = obs[3 * n_grid : 4 * n_grid].reshape(len(CHANNELS), 7, 7)
    solid = frame[CHANNELS.index("solid")]
    assert solid[4, 3] == 1 and solid[3, 3] == 0, "standing: solid below the player, not at it"
    actions = obs[4 * n_grid : 4 * n_grid + 24].reshape(6, 4)
    np.testing.assert_array_equal(actions[0], [0, 1, 0, 1])
    assert not actions[1:].any()
    on_ground, can_jump, moving_right = obs[-7:-4]
    assert on_ground == 1 and can_jump == 1 and moving_right == 1


def test_enemy_and_pit_channels_mark_them():
    enemy = Enemy(x_min=4 * TILE, x_max=4 * TILE, y=2 * TILE, phase=0, speed=0)
    stage = _flat_stage(gaps=(1,), enemies=(enemy,))
    frame = FeatureMaker(stage, 5).frame(initial_state(stage)).reshape(len(CHANNELS), 5, 5)
    # The player is at column 2 (cell 2), the enemy two columns right, the pit one left.
    enemies, pits = frame[CHANNELS.index("enemy")], frame[CHANNELS.index("pit")]
    assert enemies.sum() == 1 and enemies[2, 4]
    assert pits[3:, 1].all() and not pits[3:, 2].any()


def test_enemy_features_describe_the_nearest_enemy_ahead():
    still = Enemy(x_min=5 * TILE, x_max=5 * TILE, y=2 * TILE, phase=0, speed=0)
    walker = Enemy(x_min=7 * TILE, x_max=9 * TILE, y=2 * TILE, phase=0, speed=8)
    far = Enemy(x_min=20 * TILE, x_max=20 * TILE, y=2 * TILE, phase=0, speed=0)
    stage = _flat_stage(enemies=(still, walker, far))
    state = initial_state(stage)  # the player's centre: 2 tiles + 6 units, on the ground
    bits = enemy_bits(stage, state)
    assert bits.shape == (ENEMY_FEATURES,) and bits.sum() == 2  # dx and dy, standing still
    # The still enemy's centre is 49 units (6 half tiles, index 6 + 2) ahead, 1 unit lower.
    assert bits[8] == 1 and bits[19 + 1] == 1 and not bits[-2:].any()
    alive_without_still = state[5] & ~1
    bits = enemy_bits(stage, (*state[:5], alive_without_still, state[6]))
    # The walker: 81 units (10 half tiles) ahead, walking right.
    assert bits[12] == 1 and bits[-1] == 1 and bits[-2] == 0
    only_far = (*state[:5], 0b100, state[6])
    assert not enemy_bits(stage, only_far).any(), "8 tiles is the reach"


def test_env_appends_the_enemy_features_when_asked():
    env = gym.make(ENV_ID, **SHORT, enemy_features=True)
    gymnasium_check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (observation_size(11) + ENEMY_FEATURES,)
    plain = gym.make(ENV_ID, **SHORT).unwrapped
    obs, _ = env.reset(seed=2)  # a stage with an enemy in reach early on
    plain_obs, _ = plain.reset(seed=2)
    seen = 0
    for _ in range(40):
        np.testing.assert_array_equal(obs[: plain_obs.size], plain_obs)
        unwrapped = env.unwrapped
        np.testing.assert_array_equal(
            obs[plain_obs.size :], enemy_bits(unwrapped.stage, unwrapped._physics)
        )
        seen += int(obs[plain_obs.size :].any())
        action = unwrapped.expert_action()
        obs, *_, terminated, truncated, _ = env.step(action)
        plain_obs, *_ = plain.step(action)
        if terminated or truncated:
            break
    assert seen > 0, "the test must see an enemy in reach"
    with pytest.raises(ValueError, match="enemy_features"):
        PlatformerEnv(enemy_features="yes")


def test_planner_finishes_short_easy_stages():
    env = gym.make(ENV_ID, **SHORT)
    for stage_seed in (0, 1, 2):
        obs, info = env.reset(seed=0, options={"stage_seed": stage_seed})
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(env.unwrapped.expert_action())
            done = terminated or truncated
        assert info["finished"], f"the expert should finish stage {stage_seed}: {info}"
        assert info["task_metrics"] == {"distance": 640.0, "finished": 1.0}


def test_transition_cache_changes_no_label_and_stays_bounded():
    stage = generate_stage(7, 2)
    cached, plain = BeamPlanner(stage, transition_cache=500), BeamPlanner(stage, transition_cache=0)
    rng = np.random.default_rng(0)
    state, labels = initial_state(stage), []
    for _ in range(150):  # the planner's own moves, with a random one in three as a learner's
        buttons = cached.act(state)
        labels.append((buttons, plain.act(state)))
        assert len(cached._transitions) <= 500
        state = advance(state, int(rng.integers(16)) if rng.random() < 0.3 else buttons, stage)
        if state[6] & DONE:
            break
    assert len(labels) > 40 and all(a == b for a, b in labels)
    assert not plain._transitions, "transition_cache=0 keeps no transitions"
    with pytest.raises(ValueError, match="transition_cache"):
        BeamPlanner(stage, transition_cache=-1)


def test_stages_depend_on_seed_and_difficulty():
    easy, hard = generate_stage(4, 1), generate_stage(4, 3)
    assert easy.goal_x == 250 * TILE, "the default stage's goal is 4,000 units (250 tiles) away"
    assert generate_stage(4, 1) is easy
    assert len(hard.enemies) > len(easy.enemies) or not np.array_equal(easy.tiles, hard.tiles)
    assert not np.array_equal(generate_stage(5, 1).tiles, easy.tiles)


def test_render_draws_the_view(tmp_path):
    env = gym.make(ENV_ID, **SHORT, render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(5):
        env.step(env.unwrapped.expert_action())
    frame = env.render()
    assert frame.shape == (224, 384, 3) and frame.dtype == np.uint8
    colours = np.unique(frame.reshape(-1, 3), axis=0)
    assert len(colours) >= 4, "sky, ground, player and goal bar at least"
    assert (frame == [220, 30, 30]).all(axis=-1).any(), "the player should be drawn"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"difficulty": 0}, "difficulty"),
        ({"stage_length": 100}, "stage_length"),
        ({"grid_size": 2}, "grid_size"),
        ({"render_mode": "ansi"}, "render_mode"),
        ({"planner_slack": -1}, "planner_slack"),
    ],
)
def test_bad_arguments_name_the_problem(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PlatformerEnv(**kwargs)


def test_bad_actions_options_and_states_are_refused():
    env = gym.make(ENV_ID, **SHORT).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="4 buttons"):
        env.step(np.array([0, 2, 0, 0]))
    with pytest.raises(ValueError, match="stage_seed"):
        env.reset(options={"stage": 1})
    other = gym.make(ENV_ID, grid_size=9).unwrapped
    with pytest.raises(ValueError, match="same difficulty"):
        other.set_state(env.get_state())


def test_dagger_and_linear_svms_run_a_short_round():
    import torch

    from dagger_gym.trainers import DAgger

    torch.set_num_threads(1)
    model = DAgger(
        "MlpPolicy", ENV_ID, expert="env", steps_per_round=60, n_eval_episodes=1, seed=0
    ).learn(60)
    assert "eval_distance" in model.round_history[-1] and "eval_finished" in model.round_history[-1]
    linear = DAgger(
        "LinearPolicy",
        gym.make(ENV_ID, **SHORT),
        expert="env",
        steps_per_round=60,
        n_eval_episodes=1,
        policy_kwargs={"loss": "hinge", "l2": 1e-4},
        seed=0,
    )
    linear.learn(60)
    assert linear.dataset.actions.shape[1:] == (4,)
    action, _ = linear.predict(gym.make(ENV_ID, **SHORT).reset(seed=0)[0], deterministic=True)
    assert gym.spaces.MultiBinary(4).contains(np.asarray(action, dtype=np.int8))


def test_discrete_buttons_play_the_planners_combinations():
    from dagger_gym.envs.platformer.planner import ACTIONS

    binary = gym.make(ENV_ID, **SHORT).unwrapped
    discrete = gym.make(ENV_ID, **SHORT, discrete_buttons=True).unwrapped
    assert discrete.action_space == gym.spaces.Discrete(len(ACTIONS))
    gymnasium_check_env(discrete, skip_render_check=True)
    binary.reset(seed=0, options={"stage_seed": 2})
    discrete.reset(seed=0, options={"stage_seed": 2})
    for _ in range(30):
        index = discrete.expert_action()
        buttons = binary.expert_action()
        np.testing.assert_array_equal(
            [(ACTIONS[index] >> bit) & 1 for bit in range(4)], buttons, "the same expert label"
        )
        a = discrete.step(index)
        b = binary.step(buttons)
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:4] == b[1:4]
        if a[2] or a[3]:
            break
    discrete.reset(seed=0)
    with pytest.raises(ValueError, match="discrete_buttons"):
        discrete.step(len(ACTIONS))
    with pytest.raises(ValueError, match="discrete_buttons"):
        PlatformerEnv(discrete_buttons="yes")
