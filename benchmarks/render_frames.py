"""Write one ``rgb_array`` frame of every dagger-gym task to ``docs/`` (the README shows them).

Each env is reset with seed 0 and driven by its own expert for ``--steps`` steps, so the frame
shows the task in play. It runs headless as it is: pygame draws with SDL's dummy driver, and on
a machine without a display the MuJoCo envs choose ``MUJOCO_GL=egl`` (or ``osmesa``) themselves
before MuJoCo is imported (:mod:`dagger_gym.envs.mujoco_gl`); a ``MUJOCO_GL`` set is kept.
``--only`` writes the frames of the ids containing one of its words (``--only Fetch Kart``).

    python benchmarks/render_frames.py [--steps 30] [--output docs] [--only WORD ...]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import gymnasium as gym
import matplotlib.pyplot as plt

import dagger_gym  # noqa: F401  (registers the ids)

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
TEST_ARGUMENTS = {"DaggerGym/Handwriting-v0": {"synthetic": True}}


def main() -> None:
    """Write the frames."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--output", type=Path, default=Path("docs"))
    parser.add_argument("--only", nargs="*", default=(), help="ids containing one of these")
    args = parser.parse_args()
    args.output.mkdir(parents=True, exist_ok=True)
    for env_id in sorted(i for i in gym.registry if i.startswith("DaggerGym/")):
        if args.only and not any(word.lower() in env_id.lower() for word in args.only):
            continue
        env = gym.make(env_id, render_mode="rgb_array", **TEST_ARGUMENTS.get(env_id, {}))
        env.reset(seed=0)
        for _ in range(args.steps):
            _, _, terminated, truncated, _ = env.step(env.unwrapped.expert_action())
            if terminated or truncated:
                break
        frame = env.render()
        name = env_id.split("/")[-1].split("-")[0].lower()
        path = args.output / f"frame_{name}.png"
        plt.imsave(path, frame)
        print(f"{env_id}: {frame.shape} -> {path}")
        env.close()


if __name__ == "__main__":
    main()
