"""The ensemble's batched forward pass (``torch.func.vmap``) against a loop over its members.

:class:`~dagger_gym.policies.EnsemblePolicy` computes every member's action scores in one
vmapped call over the stacked members' weights; this prints its time per call against a plain
loop over the members, for several ensemble sizes, network widths and batch sizes (one torch
thread), and the ratio (loop / vmap: above 1, vmap is faster).

    python benchmarks/ensemble_forward.py [--repeats 200]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from gymnasium import spaces

from dagger_gym.policies import EnsemblePolicy


def per_call(function: object, obs: torch.Tensor, repeats: int) -> float:
    """Best of 3 mean seconds per call."""
    best = np.inf
    for _ in range(3):
        tic = time.perf_counter()
        for _ in range(repeats):
            function(obs)  # type: ignore[operator]
        best = min(best, (time.perf_counter() - tic) / repeats)
    return float(best)


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    torch.set_num_threads(1)
    observation_space = spaces.Box(-1.0, 1.0, (16,), np.float32)
    action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
    print("| members | net | batch | vmap (us) | loop (us) | loop / vmap |")
    print("| --- | --- | --- | --- | --- | --- |")
    for members in (5, 20):
        for width in (64, 256):
            policy = EnsemblePolicy(
                observation_space,
                action_space,
                lambda _: 1e-3,
                n_members=members,
                member_kwargs={"net_arch": [width, width]},
                seed=0,
            )
            policy.set_training_mode(False)
            for batch in (1, 256):
                obs = torch.zeros((batch, 16))
                with torch.no_grad():
                    vmap = per_call(policy.member_scores, obs, args.repeats)
                    loop = per_call(policy.member_scores_loop, obs, args.repeats)
                print(
                    f"| {members} | {width}x{width} | {batch} | {vmap * 1e6:,.0f} | "
                    f"{loop * 1e6:,.0f} | {loop / vmap:.2f} |"
                )


if __name__ == "__main__":
    main()
