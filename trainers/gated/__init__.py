"""Robot-gated interactive imitation: the learner asks the expert only where its gate fires.

:class:`SafeDAgger` (Zhang & Cho 2017), :class:`EnsembleDAgger` (Menda et al. 2019),
:class:`LazyDAgger` (Hoque et al. 2021) and :class:`ThriftyDAgger` (Hoque et al., CoRL 2021),
on the one round loop (:class:`~dagger_gym.trainers.gated.base.GatedDAgger`).
"""

from dagger_gym.trainers.gated.base import GatedDAgger
from dagger_gym.trainers.gated.ensemble_dagger import EnsembleDAgger
from dagger_gym.trainers.gated.lazy import LazyDAgger
from dagger_gym.trainers.gated.safe import SafeDAgger
from dagger_gym.trainers.gated.thrifty import ThriftyDAgger

__all__ = ["EnsembleDAgger", "GatedDAgger", "LazyDAgger", "SafeDAgger", "ThriftyDAgger"]
