"""Learning curves on the reference's axes: expert labels collected against the task metric.

Figures 7, 8 and 12 of the reference plot each method's performance against the amount of
expert data; :func:`plot_runs` draws one line per run folder (or per algorithm when several
seeds of one algorithm are given) from their ``progress.csv``. The output's extension chooses the
format (any matplotlib writes: ``.png``, ``.pdf``, ``.svg``, ...); a folder gets
``learning_curves.png`` inside it (:func:`plot_output`).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

__all__ = [
    "DEFAULT_NAME",
    "no_curve_message",
    "plot_learning_curve",
    "plot_output",
    "plot_runs",
    "progress_columns",
    "read_progress",
]

DEFAULT_NAME = "learning_curves.png"
"""The file written into a folder given as the output."""

LABELS_KEY = "dagger/expert_labels"
DATA_KEYS = (LABELS_KEY, "sysid/transitions", "time/total_timesteps")
"""The x columns, the first present is used: expert labels, or a system-identification run's
transitions collected (reference Figure 19)."""


X_NAMES = {"labels": LABELS_KEY, "interventions": "dagger/interventions_total"}
"""Short names of the x columns a user plots against (imitation runs log both)."""


def progress_columns(run_dir: str | Path) -> list[str]:
    """The columns of a run's ``progress.csv`` (empty if it has none or no header yet)."""
    path = _progress_path(run_dir)
    if not path.exists():
        return []
    with open(path, newline="", encoding="utf-8") as handle:
        return next(csv.reader(handle), [])


def _progress_path(run_dir: str | Path) -> Path:
    path = Path(run_dir)
    return path / "progress.csv" if path.is_dir() else path


def plot_output(output: str | Path) -> Path:
    """The file :func:`plot_runs` writes for ``output``, checked before anything is drawn.

    A folder (one that exists, or a path ending in a separator) gets :data:`DEFAULT_NAME`
    inside it; a name without an extension gets ``.png`` (as matplotlib would add it).

    Raises:
        ValueError: For an extension matplotlib has no writer for, naming those it has.
    """
    from matplotlib.backend_bases import FigureCanvasBase

    text = str(output)
    path = Path(output)
    if path.is_dir() or text.endswith(("/", "\\")):
        return path / DEFAULT_NAME
    if not path.suffix:
        return path.with_name(f"{path.name}.png")
    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    if path.suffix[1:].lower() not in formats:
        raise ValueError(
            f"cannot write a figure as {path}: matplotlib does not know the extension "
            f"{path.suffix!r}; use one of {', '.join('.' + name for name in formats)}."
        )
    return path


def read_progress(
    run_dir: str | Path, metric: str = "eval/mean_reward", x: str | None = None
) -> tuple[list[float], list[float]]:
    """The (expert labels, metric) pairs of one run's ``progress.csv``, rows lacking either skipped.

    Args:
        run_dir: A run folder (or the CSV itself).
        metric: The column to read.
        x: The x column (default: the first of :data:`DATA_KEYS` the run has; ``"labels"``
            and ``"interventions"`` name the expert's labels and context switches so far).

    Returns:
        Two lists of equal length.

    Raises:
        FileNotFoundError: If there is no ``progress.csv``.
        KeyError: If the metric is not a column, naming the columns there are.
    """
    path = _progress_path(run_dir)
    if not path.exists():
        raise FileNotFoundError(f"No progress.csv at {path}: is this a dagger-gym run folder?")
    with open(path, newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    x_key = X_NAMES.get(x, x) if x is not None else None
    if x_key is None:
        x_key = next((key for key in DATA_KEYS if rows and key in rows[0]), None)
    elif rows and x_key not in rows[0]:
        raise KeyError(f"{path} has no x column {x_key!r}; its columns: {sorted(rows[0])}.")
    if rows and metric not in rows[0]:
        raise KeyError(f"{path} has no column {metric!r}; its columns: {sorted(rows[0])}.")
    if rows and x_key is None:
        raise KeyError(
            f"{path} has none of the x columns {list(DATA_KEYS)}; its columns: {sorted(rows[0])}."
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
    x: str | None = None,
) -> Path:
    """Draw one learning curve per run (expert labels on x, ``metric`` on y) into a figure file.

    Args:
        run_dirs: Run folders.
        output: The file to write (its extension chooses the format), or a folder to write
            :data:`DEFAULT_NAME` into (:func:`plot_output`).
        metric: The y column (``eval/mean_reward``, ``eval/char_accuracy``, ...).
        names: Legend entries (default: each folder's name).
        title: Figure title.
        x: The x column (:func:`read_progress`): default the expert labels, or
            ``"interventions"`` (the expert's context switches) or any column.

    Returns:
        The path written.

    Raises:
        ValueError: If ``names`` does not hold one name per run, or for an output extension
            matplotlib cannot write.
        FileNotFoundError: If a run has no ``progress.csv``.
        KeyError: If a run's ``progress.csv`` lacks ``metric``.
    """
    if names is not None and len(names) != len(run_dirs):
        raise ValueError(f"{len(names)} name(s) for {len(run_dirs)} run(s); give one per run.")
    path = plot_output(output)
    curves = [read_progress(run_dir, metric, x) for run_dir in run_dirs]  # all read, then drawn
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(6, 4))
    try:
        for index, (labels, values) in enumerate(curves):
            name = names[index] if names is not None else Path(run_dirs[index]).name
            axes.plot(labels, values, marker="o", markersize=3, label=name)
        axes.set_xlabel(
            "expert labels (or transitions) collected"
            if x is None
            else {"interventions": "interventions (context switches)"}.get(x, X_NAMES.get(x, x))
        )
        axes.set_ylabel(metric)
        if title:
            axes.set_title(title)
        axes.grid(alpha=0.3)
        axes.legend()
        figure.tight_layout()
        path.parent.mkdir(parents=True, exist_ok=True)
        figure.savefig(path, dpi=100)
    finally:
        plt.close(figure)
    return path


def plot_learning_curve(
    run_dir: str | Path, metric: str, name: str, title: str | None = None
) -> Path | None:
    """Draw a run folder's ``learning_curve.png``, if the run logged ``metric``.

    A run trained with ``n_eval_episodes=0`` logs no ``eval/*`` column: that is a run without
    evaluation, not a failure, so there is no curve to draw and None is returned.

    Args:
        run_dir: The run folder (its ``progress.csv``).
        metric: The y column (the trainer's ``learning_curve_metric``); ``eval/char_accuracy``
            is drawn instead where the run logged it (the handwriting task's measure).
        name: The legend entry (the algorithm).
        title: The figure's title (the task).

    Returns:
        The file written, or None if the run did not log ``metric``.
    """
    columns = progress_columns(run_dir)
    if "eval/char_accuracy" in columns:
        metric = "eval/char_accuracy"
    if metric not in columns:
        return None
    return plot_runs([run_dir], Path(run_dir) / "learning_curve.png", metric, [name], title)


def no_curve_message(run_dir: str | Path, metric: str) -> str:
    """What to say when :func:`plot_learning_curve` drew nothing (a run without evaluation)."""
    return (
        f"No learning_curve.png: the run logged no {metric} (n_eval_episodes=0 trains without "
        f"evaluation); plot another column of its progress.csv with "
        f"`dagger-gym plot {run_dir} --metric COLUMN`."
    )
