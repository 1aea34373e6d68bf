"""dagger-gym: interactive imitation learning for Gymnasium, with SB3-style trainers.

Importing the package registers its tasks (``DaggerGym/...``) with Gymnasium;
``gymnasium.make("dagger_gym:DaggerGym/Handwriting-v0")`` imports it on demand.
"""

from dagger_gym.envs import register_envs

__version__ = "0.1.0"

register_envs()

__all__ = ["__version__", "register_envs"]
