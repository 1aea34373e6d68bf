"""Labels per second of a DAgger round: local VecEnvs against Ray workers and a simulated cluster.

Three experts, from cheap to dear: CartPole-v1's state-feedback expert (microseconds), the same
expert made to compute for 5 ms per label (:class:`~dagger_gym.experts.CostlyExpert`, a busy
loop), and the platformer's beam-search planner (DaggerGym/Platformer-v0, about 0.5-0.9 ms
per label). Each runs with 4 envs in all, on:

- ``local``: one process, a ``DummyVecEnv`` of 4 envs (the reference of each case);
- ``subproc``: SB3's ``SubprocVecEnv``, one process per env;
- ``ray 1x4``, ``ray 2x2``: one Ray worker with 4 envs, two with 2, on this machine;
- ``cluster 2x2``: two workers on two nodes of a simulated cluster (``ray.cluster_utils``),
  loopback only, one CPU each.

The learner acts after round 1 (DAgger's indicator schedule), so each step also costs a policy
forward pass in the worker. A rate is labels over the round's wall-clock collection time
(``round_history["collect_time"]``: broadcast, collection, shards back, merge into D), the best
of the rounds after the first; the raw step rate of CartPole-v1 in the same run is printed as the
machine's yardstick. The last table is the driver's own cost: merging shards into D, per shard
and per row, and a round's fixed cost (broadcast and gather of a round of one step per env),
from which the README projects 10 and 100 machines.

    python benchmarks/distributed_collection.py [--rounds 4] [--quick]
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

import gymnasium as gym
import numpy as np

os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")  # Ray on 127.0.0.1 only
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv

import dagger_gym  # noqa: F401  (registers the tasks)
from dagger_gym.experts import CostlyExpert, expert_for
from dagger_gym.extras import MissingExtraError, require_extra
from dagger_gym.trainers import DAgger
from dagger_gym.trainers.collectors.ray import Shard, merge_shards

N_ENVS = 4
NEEDS = 'Ray is the [ray] extra: pip install "dagger-gym[ray]".'


def cartpole_rate(steps: int = 20_000) -> float:
    """Raw CartPole-v1 steps per second (random actions): the machine's yardstick."""
    env = gym.make("CartPole-v1")
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(2, size=steps)
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(int(action))
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def run_rate(env_id: str, expert: Any, steps: int, rounds: int, **kwargs: Any) -> float:
    """Best labels per second of collection over rounds 2.. of a DAgger run."""
    model = DAgger(
        "MlpPolicy",
        env_id,
        expert=expert,
        steps_per_round=steps,
        n_eval_episodes=0,
        learner_kwargs={"gradient_steps": 20},
        seed=0,
        **kwargs,
    )
    model.learn(steps * rounds)
    if getattr(model.collector, "close", None) is not None:
        model.collector.close()
    times = [row["collect_time"] for row in model.round_history[1:]]
    return steps / min(times)


def subproc_env(env_id: str, expert: Any) -> Any:
    return make_vec_env(
        env_id,
        n_envs=N_ENVS,
        vec_env_cls=SubprocVecEnv,
        wrapper_class=DAgger.wrap_training_env,
        wrapper_kwargs={"expert": expert},
    )


def ray_layouts(cases: dict[str, tuple[str, Any, int]], rounds: int) -> dict[str, dict[str, float]]:
    """Rates of every case on Ray: one machine (1x4, 2x2), then a simulated 2-node cluster."""
    import ray
    from ray.cluster_utils import Cluster

    rates: dict[str, dict[str, float]] = {name: {} for name in cases}
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    for name, (env_id, expert, steps) in cases.items():
        for workers in (1, 2):
            layout = f"ray {workers}x{N_ENVS // workers}"
            rates[name][layout] = run_rate(
                env_id, expert, steps, rounds, n_envs=N_ENVS, collector="ray", num_workers=workers
            )
    ray.shutdown()
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
    for _ in range(2):
        cluster.add_node(num_cpus=1)
    ray.init(address=cluster.address, include_dashboard=False, log_to_driver=False)
    cluster.wait_for_nodes()
    for name, (env_id, expert, steps) in cases.items():
        rates[name]["cluster 2x2"] = run_rate(
            env_id, expert, steps, rounds, n_envs=N_ENVS, collector="ray", num_workers=2
        )
    ray.shutdown()
    cluster.shutdown()
    return rates


def merge_cost(rows_per_shard: int, n_shards: int, obs_dim: int) -> float:
    """Seconds the driver takes to merge ``n_shards`` shards into D (best of 5)."""
    from dagger_gym.data import AggregatedDataset

    rng = np.random.default_rng(0)
    space = gym.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
    shards = [
        Shard(
            observations=rng.standard_normal((rows_per_shard, obs_dim)).astype(np.float32),
            actions=rng.integers(2, size=rows_per_shard),
            episodes=np.full(rows_per_shard, index, dtype=np.int64),
            steps=np.arange(rows_per_shard),
            weights=np.ones(rows_per_shard, dtype=np.float32),
            costs=None,
            step_index=np.arange(rows_per_shard),
            env_index=np.full(rows_per_shard, index, dtype=np.int64),
            steps_collected=rows_per_shard,
            expert_actions_executed=0,
            episode_counts=np.zeros(1, dtype=np.int64),
        )
        for index in range(n_shards)
    ]
    best = np.inf
    for _ in range(5):
        dataset = AggregatedDataset(space, gym.spaces.Discrete(2))
        start = time.perf_counter()
        dataset.extend(**merge_shards(shards), round_number=1)  # type: ignore[arg-type]
        best = min(best, time.perf_counter() - start)
    return best


def driver_cost(workers: int, steps: int, cluster: bool = False) -> tuple[float, float]:
    """The driver's CPU seconds per round, and the round's wall time, for cheap rounds.

    ``steps`` labels per round over ``workers`` workers of one env (CartPole, cheap expert): the
    driver's CPU time is its broadcast, its wait on and receipt of the shards, and the merge.
    """
    model = DAgger(
        "MlpPolicy",
        "CartPole-v1",
        steps_per_round=steps,
        n_eval_episodes=0,
        learner_kwargs={"gradient_steps": 1},
        n_envs=workers,
        collector="ray",
        num_workers=workers,
        seed=0,
    )
    cpu: list[float] = []

    class Probe(BaseCallback):
        def _on_step(self) -> bool:  # called once per Ray round, after its merge
            cpu.append(model.collector.driver_cpu_seconds)
            return True

    model.learn(steps * 12, callback=Probe())
    model.collector.close()
    wall = float(np.median([row["collect_time"] for row in model.round_history[2:]]))
    return float(np.median(cpu[2:])), wall


def driver_costs() -> dict[tuple[int, int], tuple[float, float]]:
    """(workers, labels per round) -> (driver CPU, wall time) per round, on a 2-node cluster."""
    import ray
    from ray.cluster_utils import Cluster

    costs = {}
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
    for _ in range(2):
        cluster.add_node(num_cpus=1)
    ray.init(address=cluster.address, include_dashboard=False, log_to_driver=False)
    cluster.wait_for_nodes()
    for workers in (1, 2):
        for steps in (workers, 2_000):
            costs[workers, steps] = driver_cost(workers, steps)
    ray.shutdown()
    cluster.shutdown()
    return costs


def projection(
    costs: dict[tuple[int, int], tuple[float, float]], per_worker: dict[str, float]
) -> None:
    """Labels/s for 10 and 100 machines of 2 workers, from the measured rates and driver costs.

    Driver CPU per round ~ fixed + per_worker * W + per_label * S (fitted from the four
    measurements), a round of S = 1,000 labels per worker takes S / (W r) in the workers and
    then the driver's time, and the projection is S over the sum. ``per_label`` is an upper
    bound: it also holds the CPU Ray's threads spend in the driver while it waits.
    """
    per_extra_worker = costs[2, 2][0] - costs[1, 1][0]
    fixed = costs[1, 1][0] - per_extra_worker
    per_label = max((costs[1, 2_000][0] - costs[1, 1][0]) / 1_999, 0.0)
    print(
        f"\nDriver CPU per round ~ {fixed * 1e3:.1f} ms + {per_extra_worker * 1e3:.2f} ms per "
        f"worker + {per_label * 1e6:.1f} us per label (fitted; loopback, one machine)"
    )
    rows = []
    for name, rate in per_worker.items():
        for machines in (10, 100):
            workers = 2 * machines
            labels = 1_000 * workers
            driver = fixed + per_extra_worker * workers + per_label * labels
            collect = labels / (workers * rate)
            rows.append(
                [
                    name,
                    str(machines),
                    f"{rate:,.0f}",
                    f"{workers * rate:,.0f}",
                    f"{labels / (collect + driver):,.0f}",
                    f"{driver / (collect + driver):.0%}",
                ]
            )
        rows.append([name, "driver-bound", "", "", f"{1 / per_label:,.0f}", "100%"])
    table(
        rows,
        ["case", "machines (2 workers)", "per worker", "ideal", "projected labels/s", "driver"],
    )


def table(rows: list[list[str]], header: list[str]) -> None:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    print("| " + " | ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)) + " |")
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for row in rows:
        print("| " + " | ".join(str(c).ljust(w) for c, w in zip(row, widths, strict=True)) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog=NEEDS,
        formatter_class=argparse.RawDescriptionHelpFormatter,  # the pip line unbroken
    )
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--quick", action="store_true", help="smaller rounds (a smoke test)")
    args = parser.parse_args()
    try:
        require_extra("ray", "this benchmark")
    except MissingExtraError as error:
        parser.exit(2, f"{parser.prog}: error: {error}\n")
    torch.set_num_threads(1)
    scale = 4 if args.quick else 1
    cheap = expert_for("CartPole-v1")
    cases: dict[str, tuple[str, Any, int]] = {
        "CartPole, cheap expert": ("CartPole-v1", cheap, 8_000 // scale),
        "CartPole, expert at 5 ms/label": ("CartPole-v1", CostlyExpert(cheap, 0.005), 800 // scale),
        "Platformer, beam-search planner": ("DaggerGym/Platformer-v0", None, 1_200 // scale),
    }
    yardstick = cartpole_rate()
    print(f"CartPole-v1 raw step rate in this run: {yardstick:,.0f} steps/s (one process)\n")
    rates: dict[str, dict[str, float]] = {name: {} for name in cases}
    for name, (env_id, expert, steps) in cases.items():
        resolved = expert if expert is not None else expert_for(env_id)
        rates[name]["local"] = run_rate(env_id, expert, steps, args.rounds, n_envs=N_ENVS)
        rates[name]["subproc"] = run_rate(
            subproc_env(env_id, resolved), resolved, steps, args.rounds
        )
    for name, by_layout in ray_layouts(cases, args.rounds).items():
        rates[name].update(by_layout)
    rows = []
    for name, by_layout in rates.items():
        base = by_layout["local"]
        for layout, rate in by_layout.items():
            rows.append([name, layout, f"{rate:,.0f}", f"{rate / base:.2f}x"])
    print(f"Labels per second of a DAgger round, {N_ENVS} envs, best of rounds 2-{args.rounds}")
    table(rows, ["case", "collector", "labels/s", "vs local"])

    print("\nThe driver's cost (what limits many machines)")
    merge_rows = []
    for shards in (2, 20, 200):
        seconds = merge_cost(1_000, shards, obs_dim=4)
        merge_rows.append(
            [
                f"{shards} shards x 1,000 rows",
                f"{seconds * 1e3:.2f} ms",
                f"{seconds / (shards * 1000) * 1e9:.0f} ns",
            ]
        )
    table(merge_rows, ["merge into D (CartPole rows)", "time", "per row"])
    print()
    costs = driver_costs()
    table(
        [
            [str(w), f"{n:,}", f"{cpu * 1e3:.1f} ms", f"{wall * 1e3:.1f} ms"]
            for (w, n), (cpu, wall) in costs.items()
        ],
        ["workers", "labels/round", "driver CPU/round", "round wall time"],
    )
    projection(costs, {name: rates[name]["ray 2x2"] / 2 for name in rates})


if __name__ == "__main__":
    main()
