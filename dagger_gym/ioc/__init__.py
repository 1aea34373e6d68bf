"""Inverse optimal control in a given tabular model (reference §5.3).

Maximum-entropy IOC (:func:`maxent_ioc`: soft value iteration, feature matching by L-BFGS on
the demonstrations' likelihood) and max-margin planning (:func:`max_margin_planning`:
loss-augmented planning, subgradient descent on w). Both take the model ``P`` (S, A, S), the
features ``f(s, a)`` (S, A, K) of a cost linear in them and the demonstrations' states and
actions (N, H); :func:`maxent_ioc_problems` shares w across several models (maps).
:class:`OutcomeModel` learns how moves turn out (Dirichlet counts), the model that IOC with
unknown dynamics (Algorithm 5.4, :mod:`dagger_gym.trainers`) updates each round.
"""

from dagger_gym.ioc.margin import (
    max_margin_planning,
    max_margin_planning_problems,
    optimal_policy,
    value_plan,
)
from dagger_gym.ioc.maxent import (
    IOCProblem,
    IOCResult,
    demonstration_counts,
    expected_counts,
    maxent_ioc,
    maxent_ioc_problems,
    soft_value_iteration,
    visitation,
)
from dagger_gym.ioc.outcomes import OutcomeModel

__all__ = [
    "IOCProblem",
    "IOCResult",
    "OutcomeModel",
    "demonstration_counts",
    "expected_counts",
    "max_margin_planning",
    "max_margin_planning_problems",
    "maxent_ioc",
    "maxent_ioc_problems",
    "optimal_policy",
    "soft_value_iteration",
    "value_plan",
    "visitation",
]
