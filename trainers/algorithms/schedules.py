"""beta_i schedules: how often the expert acts during round i (reference §4.1).

DAgger runs pi_i = beta_i pi* + (1 - beta_i) pi_hat_i; its guarantees need only that the
average of beta_1..beta_N goes to 0. Schedules are given as strings so that zoo files can name
them: ``"indicator"`` (beta_i = I(i = 1), the parameter-free default), ``"exponential:p"``
(beta_i = p^(i-1)), ``"linear:N"`` (from 1 down to 0 over N rounds), ``"constant:b"`` or a
plain number, or any callable ``round -> beta``.
"""

from __future__ import annotations

from collections.abc import Callable

from dagger_gym.naming import did_you_mean

__all__ = ["BetaSchedule", "make_beta_schedule"]

BetaSchedule = Callable[[int], float]
_NAMES = ("indicator", "exponential", "linear", "constant")


class _Schedule:
    """A named, picklable schedule (so that saved models keep it)."""

    def __init__(self, name: str, parameter: float | None) -> None:
        self.name = name
        self.parameter = parameter

    def __call__(self, round_number: int) -> float:
        i, p = round_number, self.parameter
        if self.name == "indicator":
            return 1.0 if i == 1 else 0.0
        if self.name == "exponential":
            assert p is not None
            return float(p ** (i - 1))
        if self.name == "linear":
            assert p is not None
            return float(max(0.0, 1.0 - (i - 1) / p))
        assert p is not None
        return float(p)

    def __repr__(self) -> str:
        return self.name if self.parameter is None else f"{self.name}:{self.parameter:g}"


def make_beta_schedule(schedule: str | float | BetaSchedule) -> BetaSchedule:
    """Turn a schedule spec into a function of the (1-based) round.

    Args:
        schedule: A name with an optional parameter (``"exponential:0.5"``), a number in [0, 1]
            (constant), or a callable.

    Returns:
        A function ``round -> beta`` whose values are checked to lie in [0, 1] when used.

    Raises:
        ValueError: For an unknown name (naming the closest), a bad parameter, or a number
            outside [0, 1].
    """
    if callable(schedule):
        return _Checked(schedule)
    if isinstance(schedule, int | float) and not isinstance(schedule, bool):
        return make_beta_schedule(f"constant:{float(schedule)}")
    if not isinstance(schedule, str):
        raise TypeError(
            f"beta_schedule must be a string, a number or a callable, got {schedule!r}."
        )
    name, _, argument = schedule.partition(":")
    name = name.strip().lower()
    if name not in _NAMES:
        hint = did_you_mean(name, _NAMES)
        raise ValueError(
            f"Unknown beta schedule {schedule!r}.{hint} Use 'indicator', 'exponential:p', "
            "'linear:N', 'constant:b', a number in [0, 1], or a callable round -> beta."
        )
    defaults = {"indicator": None, "exponential": 0.5, "linear": 10.0, "constant": None}
    try:
        parameter = float(argument) if argument.strip() else defaults[name]
    except ValueError:
        example = {"exponential": "'exponential:0.5'", "linear": "'linear:10'"}.get(
            name, "'constant:0.5'"
        )
        raise ValueError(
            f"The parameter of the beta schedule {schedule!r} is not a number: write e.g. "
            f"{example}."
        ) from None
    if name == "indicator" and argument.strip():
        raise ValueError(f"The 'indicator' schedule takes no parameter, got {schedule!r}.")
    if name == "constant" and (parameter is None or not 0.0 <= parameter <= 1.0):
        raise ValueError(f"A constant beta must lie in [0, 1], got {schedule!r}.")
    if name == "exponential" and not 0.0 <= parameter <= 1.0:  # type: ignore[operator]
        raise ValueError(f"The decay p of 'exponential:p' must lie in [0, 1], got {schedule!r}.")
    if name == "linear" and not parameter > 0:  # type: ignore[operator]
        raise ValueError(f"The ramp length N of 'linear:N' must be positive, got {schedule!r}.")
    return _Schedule(name, parameter)


class _Checked:
    """A user's callable, with its values checked."""

    def __init__(self, function: BetaSchedule) -> None:
        self.function = function

    def __call__(self, round_number: int) -> float:
        beta = float(self.function(round_number))
        if not 0.0 <= beta <= 1.0:
            raise ValueError(
                f"The beta schedule returned {beta} for round {round_number}; beta lies in [0, 1]."
            )
        return beta
