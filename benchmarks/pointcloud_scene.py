"""Speed and class shares of the synthetic urban lidar scenes (the point-cloud task's data).

The scenes stand in for VMR-Oakland (Munoz et al. 2009), the data set of Ross et al. 2011
(reference §4.2, "Table 1"). For each size in ``--sizes`` (points per scene), over the scenes
of seeds 0 .. ``--seeds`` - 1, prints the mean class shares (percent) and the mean seconds to
generate the scene (``make_scene``), to scan it (``scan``), to featurise it
(``point_features``, default scales) and to find its neighbour graph (``neighbours``, k = 8).
Times are CPU time of this process (``time.process_time``), the best of ``--repeats`` runs of
each step; the targets are a 20,000-point scan well under 2 s, 100,000 points under about 10 s,
and featurising 100,000 points in a few seconds, on one core.

    python benchmarks/pointcloud_scene.py [--sizes 20000 100000] [--seeds 5] [--repeats 1]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from dagger_gym.envs.pointcloud.features import neighbours, point_features, scene_statistics
from dagger_gym.envs.pointcloud.lidar import scan
from dagger_gym.envs.pointcloud.scene import CLASSES, make_scene


def timed(run: Callable[[], Any], repeats: int) -> tuple[Any, float]:
    """``run()``'s result and its best CPU seconds over ``repeats`` calls."""
    best, result = np.inf, None
    for _ in range(repeats):
        start = time.process_time()
        result = run()
        best = min(best, time.process_time() - start)
    return result, best


def measure(n_points: int, seeds: int, repeats: int) -> dict[str, float]:
    rows: list[dict[str, float]] = []
    for seed in range(seeds):
        scene, t_scene = timed(lambda seed=seed: make_scene(seed), repeats)
        (points, labels), t_scan = timed(
            lambda scene=scene, seed=seed: scan(scene, n_points, np.random.default_rng(seed)),
            repeats,
        )
        _, t_features = timed(lambda points=points: point_features(points), repeats)
        _, t_graph = timed(lambda points=points: neighbours(points, 8), repeats)
        row = {name: 100 * share for name, share in scene_statistics(labels).items()}
        row.update(scene=t_scene, scan=t_scan, features=t_features, graph=t_graph)
        rows.append(row)
    return {key: float(np.mean([r[key] for r in rows])) for key in rows[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[20_000, 100_000])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    shares = " ".join(f"{name[:6]:>7}" for name in CLASSES)
    print(f"{'points':>8} | {shares} | {'scene s':>8} {'scan s':>7} {'feat. s':>8} {'knn s':>6}")
    for n in args.sizes:
        m = measure(n, args.seeds, args.repeats)
        values = " ".join(f"{m[name]:6.2f}%" for name in CLASSES)
        print(
            f"{n:>8} | {values} | {m['scene']:8.3f} {m['scan']:7.3f} {m['features']:8.3f} "
            f"{m['graph']:6.3f}"
        )
    print(f"(mean over seeds 0..{args.seeds - 1}; shares in percent of the scan's points)")


if __name__ == "__main__":
    main()
