"""Vectorised checks of the labels an expert returns, one check per action-space type.

Every batch of labels passes through one of these before it reaches the aggregated dataset
(reference Algorithm 4.1: ``D <- D U {(s, pi*(s))}``): a NaN, an out-of-range class or a badly
shaped label stored silently would only surface later, as a torch error deep inside training or
as a column silently dropped. The checks run on every query, so the common case (labels of the
right dtype and shape, all good) takes a fast path of a few hundred nanoseconds: one label is
read with ``ndarray.item()``, small batches are checked on Python lists, which beats numpy's
per-call overhead, and large ones with numpy reductions; anything else takes the full path,
which casts, reshapes and names the first bad label (``benchmarks/expert_check_overhead.py``
prints the cost).

What is refused, per space:

- ``Discrete``: a shape other than one label per observation, a dtype that is not a number,
  non-integer or non-finite values, values outside ``start .. start + n - 1``;
- ``Box``: a shape other than ``(batch, *space.shape)`` (a flat row of the same size is
  reshaped), a dtype that is not a number, NaN or infinite values. Finite values outside the
  bounds are *clipped* to them, with a warning the first time: an expert written as a feedback
  law (LQR, PD) legitimately saturates, and the env would execute the clipped action anyway
  (Stable-Baselines3 clips Box actions before ``env.step``, Gymnasium's classic-control envs
  clip the torque), so the clipped label is the action the learner should imitate;
- ``MultiDiscrete`` and ``MultiBinary``: the shape, non-integer values, values out of range;
- any other space: one ``space.contains`` per label.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = ["LabelCheck", "LabelProblem", "WhereLabel", "make_label_check", "show_label"]

_SMALL = 16
"""Batches up to this many numbers are checked on Python lists (cheaper than numpy calls)."""

_NUMBER_KINDS = "biuf"

_INT64 = np.dtype(np.int64)


WhereLabel = Callable[[int | None], str]
"""Maps the batch row of a bad label (None: the whole batch) to a phrase for the message."""


def show_label(value: Any) -> str:
    """A label (or batch) for an error message: short, with its dtype and shape."""
    if isinstance(value, np.generic):
        return f"{value.item()!r} (dtype {value.dtype})"
    if isinstance(value, np.ndarray):
        text = np.array2string(value, threshold=8, edgeitems=2, separator=", ")
        text = " ".join(text.split())  # one line, also for a batch of rows
        shape = f", shape {value.shape}" if value.ndim else ""
        return f"{text} (dtype {value.dtype}{shape})"
    text = repr(value)
    return text if len(text) <= 200 else text[:200] + "..."


class LabelProblem(Exception):
    """A bad label found by a :class:`LabelCheck`; the expert turns it into an ``ExpertError``.

    Attributes:
        row: The index in the batch of the first bad label, or None when the whole batch is bad
            (its shape or dtype).
        value: The bad label (or batch).
        reason: What is wrong with it.
    """

    def __init__(self, row: int | None, value: Any, reason: str) -> None:
        super().__init__(reason)
        self.row = row
        self.value = value
        self.reason = reason


class LabelCheck:
    """Casts a batch of labels to the space's dtype and checks every one of them.

    :meth:`check` is a plain method, not ``__call__``: the expert keeps the bound method, which
    Python calls faster than an instance's ``__call__``.

    Args:
        space: The expert's action space.
    """

    def __init__(self, space: gym.Space[Any]) -> None:
        self.space = space

    def check(self, actions: Any, n_rows: int) -> np.ndarray:
        """Check ``actions``, a batch of ``n_rows`` labels, and return it cast.

        Raises:
            LabelProblem: At the first bad label (or a bad batch).
        """
        actions = np.asarray(actions)
        if actions.ndim == 0 or len(actions) != n_rows:
            raise LabelProblem(None, actions, _count_reason(actions, n_rows))
        for row, action in enumerate(actions):
            if not self.space.contains(action):
                raise LabelProblem(row, action, f"it lies outside its action space {self.space}")
        return actions


def _count_reason(actions: np.ndarray, n_rows: int) -> str:
    return f"an array of shape {actions.shape} where one label per observation ({n_rows}) is due"


def _shape_reason(actions: np.ndarray, shape: tuple[int, ...]) -> str:
    return f"an array of shape {actions.shape} where {shape} is due (one label per observation)"


def _reshaped(actions: np.ndarray, n_rows: int, shape: tuple[int, ...]) -> np.ndarray:
    """``actions`` in ``shape``, if it holds as many numbers, one row per observation."""
    if actions.shape == shape:
        return actions
    if actions.size != int(np.prod(shape)) or (actions.ndim and len(actions) != n_rows):
        reason = (
            _count_reason(actions, n_rows) if len(shape) == 1 else _shape_reason(actions, shape)
        )
        raise LabelProblem(None, actions, reason)
    return actions.reshape(shape)  # a (n, 1) column, a flat row, a scalar for one label


def _first_bad_row(bad: np.ndarray) -> int:
    return int(np.flatnonzero(bad.reshape(len(bad), -1).any(axis=1))[0])


def _as_integers(actions: np.ndarray) -> np.ndarray:
    """The labels as int64, refusing non-numbers and non-integer or non-finite floats."""
    kind = actions.dtype.kind
    if kind in "iub":
        return actions.astype(np.int64, copy=False)
    if kind != "f":
        raise LabelProblem(
            None, actions, f"labels of dtype {actions.dtype}, which is not a number type"
        )
    bad = ~np.isfinite(actions) | (np.rint(actions) != actions)
    if bad.any():
        row = _first_bad_row(bad)
        raise LabelProblem(row, actions[row], "it is not a finite integer")
    return actions.astype(np.int64)


class DiscreteCheck(LabelCheck):
    """Labels of a ``Discrete(n, start)`` space: one integer in ``start .. start + n - 1`` each."""

    def __init__(self, space: gym.spaces.Discrete) -> None:
        super().__init__(space)
        self.low = int(space.start)
        self.high = int(space.start + space.n)  # exclusive

    def check(self, actions: Any, n_rows: int) -> np.ndarray:
        """Check and cast to int64, shape ``(n_rows,)``."""
        if type(actions) is np.ndarray and actions.dtype is _INT64 and actions.shape == (n_rows,):
            if n_rows == 1:  # one query of QueryExpert: the case to keep cheap
                if self.low <= actions.item() < self.high:
                    return actions
            elif self._in_range(actions):
                return actions
        return self._full_check(actions, n_rows)

    def _in_range(self, actions: np.ndarray) -> bool:
        if len(actions) <= _SMALL:
            values = actions.tolist()
            return not values or (self.low <= min(values) and max(values) < self.high)
        return bool(self.low <= actions.min() and actions.max() < self.high)

    def _full_check(self, actions: Any, n_rows: int) -> np.ndarray:
        actions = _as_integers(_reshaped(np.asarray(actions), n_rows, (n_rows,)))
        if not self._in_range(actions):
            row = _first_bad_row((actions < self.low) | (actions >= self.high))
            raise LabelProblem(
                row,
                actions[row],
                f"it lies outside its action space {self.space} (integers "
                f"{self.low}..{self.high - 1})",
            )
        return actions


class BoxCheck(LabelCheck):
    """Labels of a ``Box``: finite, of the space's shape; clipped into the bounds.

    Args:
        space: The Box.
        on_clip: Called with the first clipped label (row, value) whenever labels are clipped.
    """

    def __init__(
        self, space: gym.spaces.Box, on_clip: Callable[[int, np.ndarray], None] | None = None
    ) -> None:
        super().__init__(space)
        self.shape = space.shape
        self.one_row_shape = (1, *space.shape)
        self.dtype = np.dtype(space.dtype)
        self.integer = self.dtype.kind in "iu"
        self.low, self.high = space.low, space.high
        low, high = space.low.ravel(), space.high.ravel()
        self.uniform = low.size > 0 and bool(np.all(low == low[0]) and np.all(high == high[0]))
        self.uniform_bounds = (float(low[0]), float(high[0])) if low.size else (0.0, 0.0)
        self.bounded = bool(np.all(np.isfinite(low)) and np.all(np.isfinite(high)))
        self.on_clip = on_clip

    def check(self, actions: Any, n_rows: int) -> np.ndarray:
        """Check, cast to the space's dtype with shape ``(n_rows, *shape)``, and clip."""
        shape = self.one_row_shape if n_rows == 1 else (n_rows, *self.shape)
        if type(actions) is np.ndarray and actions.dtype is self.dtype and actions.shape == shape:
            if actions.size == 1:  # one query of QueryExpert on a one-dimensional Box
                value = actions.item()
                low, high = self.uniform_bounds
                if math.isfinite(value) and low <= value <= high:
                    return actions
            elif self._within(actions):
                return actions
        return self._full_check(actions, n_rows, shape)

    def _within(self, actions: np.ndarray) -> bool:
        """Whether every label is finite and within the bounds."""
        if not actions.size:
            return True
        if not self.uniform:
            finite = self.bounded or bool(np.isfinite(actions).all())
            return finite and bool((actions >= self.low).all() and (actions <= self.high).all())
        low, high = self.uniform_bounds
        if actions.size <= _SMALL:
            values = actions.ravel().tolist()
            # sum() propagates NaN and inf, which min() and max() of a list skip over
            return math.isfinite(sum(values)) and low <= min(values) and max(values) <= high
        lowest, highest = actions.min(), actions.max()  # NaN if any label is
        finite = self.bounded or (math.isfinite(lowest) and math.isfinite(highest))
        return bool(finite and low <= lowest and highest <= high)

    def _full_check(self, actions: Any, n_rows: int, shape: tuple[int, ...]) -> np.ndarray:
        actions = _reshaped(np.asarray(actions), n_rows, shape)
        if actions.dtype.kind not in _NUMBER_KINDS or self.integer:
            actions = _as_integers(actions)  # NaN cast to an integer dtype would be garbage
        actions = actions.astype(self.dtype, copy=False)
        if self._within(actions):
            return actions
        if actions.dtype.kind == "f":
            bad = ~np.isfinite(actions)
            if bad.any():
                row = _first_bad_row(bad)
                raise LabelProblem(row, actions[row], "it is not finite (NaN or infinite)")
        outside = (actions < self.low) | (actions > self.high)
        if not outside.any():
            return actions  # a float sum overflowed on finite values within the bounds
        if self.on_clip is not None:
            row = _first_bad_row(outside)
            self.on_clip(row, actions[row])
        return np.clip(actions, self.low, self.high).astype(self.dtype, copy=False)


class MultiDiscreteCheck(LabelCheck):
    """Labels of a ``MultiDiscrete``: integers ``start <= a < start + nvec``, elementwise."""

    def __init__(self, space: gym.spaces.MultiDiscrete) -> None:
        super().__init__(space)
        self.shape = space.shape
        self.low = np.asarray(getattr(space, "start", np.zeros_like(space.nvec)))
        self.high = self.low + space.nvec  # exclusive

    def check(self, actions: Any, n_rows: int) -> np.ndarray:
        """Check and cast to int64, shape ``(n_rows, *nvec.shape)``."""
        actions = _as_integers(_reshaped(np.asarray(actions), n_rows, (n_rows, *self.shape)))
        bad = (actions < self.low) | (actions >= self.high)
        if bad.any():
            row = _first_bad_row(bad)
            raise LabelProblem(row, actions[row], f"it lies outside its action space {self.space}")
        return actions


class MultiBinaryCheck(LabelCheck):
    """Labels of a ``MultiBinary``: 0 or 1 everywhere."""

    def __init__(self, space: gym.spaces.MultiBinary) -> None:
        super().__init__(space)
        self.shape = space.shape

    def check(self, actions: Any, n_rows: int) -> np.ndarray:
        """Check and cast to int64, shape ``(n_rows, *shape)``."""
        actions = _as_integers(_reshaped(np.asarray(actions), n_rows, (n_rows, *self.shape)))
        bad = (actions != 0) & (actions != 1)
        if bad.any():
            row = _first_bad_row(bad)
            raise LabelProblem(row, actions[row], "it holds values other than 0 and 1")
        return actions


def make_label_check(
    space: gym.Space[Any], on_clip: Callable[[int, np.ndarray], None] | None = None
) -> LabelCheck:
    """The check for labels of ``space``.

    Args:
        space: An expert's action space.
        on_clip: For Box spaces, called with ``(row, label)`` of the first label clipped in a
            batch that needed clipping.

    Returns:
        A :class:`LabelCheck`, whose ``check(actions, n_rows)`` returns the cast labels and
        raises :class:`LabelProblem`.
    """
    if isinstance(space, gym.spaces.Discrete):
        return DiscreteCheck(space)
    if isinstance(space, gym.spaces.Box):
        return BoxCheck(space, on_clip)
    if isinstance(space, gym.spaces.MultiDiscrete):
        return MultiDiscreteCheck(space)
    if isinstance(space, gym.spaces.MultiBinary):
        return MultiBinaryCheck(space)
    return LabelCheck(space)
