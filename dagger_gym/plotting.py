"""Learning curves on the reference's axes: expert labels collected against the task metric.

Figures 7, 8 and 12 of the reference plot each method's performance against the amount of
expert data; :func:`plot_runs` draws one line per run folder (or per algorithm when several
seeds of one algorithm are given) from their ``progress.csv``.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

__all__ = ["plot_runs", "read_progress"]

LABELS_KEY = "dagger/expert_labels"
DATA_KEYS = (LABELS_KEY, "sysid/transitions", "time/total_timesteps")
"""The x columns, the first present is used: expert labels, or a system-identification run's
transitions collected (reference Figure 19)."""


def read_progress(
    run_dir: str | Path, metric: str = "eval/mean_reward"
) -> tuple[list[float], list[float]]:
    """The (expert labels, metric) pairs of one run's ``progress.csv``, rows lacking either skipped.

    Args:
        run_dir: A run folder (or the CSV itself).
        metric: The column to read.

    Returns:
        Two lists of equal length.

    Raises:
        FileNotFoundError: If there is no ``progress.csv``.
        KeyError: If the metric is not a column, naming the columns there are.
    """
    path = Path(run_dir)
    if path.is_dir():
        path = path / "progress.csv"
    if not path.exists():
        raise FileNotFoundError(f"No progress.csv at {path}: is this a dagger-gym run folder?")
    with open(path, newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    x_key = next((key for key in DATA_KEYS if rows and key in rows[0]), None)
    if rows and (metric not in rows[0] or x_key is None):
        raise KeyError(
            f"{path} has no column {metric!r} or none of {list(DATA_KEYS)}; columns: "
            f"{sorted(rows[0])}."
        )
    labels, values = [], []
    for row in rows:
        if row.get(metric) and row.get(x_key):
            labels.append(float(row[x_key]))
            values.append(float(row[metric]))
    return labels, values


def plot_runs(
    run_dirs: Sequence[str | Path],
    output: str | Path,
    metric: str = "eval/mean_reward",
    names: Sequence[str] | None = None,
    title: str | None = None,
) -> Path:
    """Draw one learning curve per run (expert labels on x, ``metric`` on y) into a PNG.

    Args:
        run_dirs: Run folders.
        output: The PNG to write.
        metric: The y column (``eval/mean_reward``, ``eval/char_accuracy``, ...).
        names: Legend entries (default: each folder's name).
        title: Figure title.

    Returns:
        The path written.

    Raises:
        ValueError: If ``names`` does not hold one name per run.
        FileNotFoundError: If a run has no ``progress.csv``.
        KeyError: If a run's ``progress.csv`` lacks ``metric``.
    """
    if names is not None and len(names) != len(run_dirs):
        raise ValueError(f"{len(names)} name(s) for {len(run_dirs)} run(s); give one per run.")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(6, 4))
    for index, run_dir in enumerate(run_dirs):
        labels, values = read_progress(run_dir, metric)
        name = names[index] if names is not None else Path(run_dir).name
        axes.plot(labels, values, marker="o", markersize=3, label=name)
    axes.set_xlabel("expert labels (or transitions) collected")
    axes.set_ylabel(metric)
    if title:
        axes.set_title(title)
    axes.grid(alpha=0.3)
    axes.legend()
    figure.tight_layout()
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(output, dpi=100)
    plt.close(figure)
    return output
