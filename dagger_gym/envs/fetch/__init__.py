"""The Fetch arm tasks (``DaggerGym/FetchReach-v0``, ``FetchPush-v0``, ``FetchPickAndPlace-v0``).

gymnasium-robotics' Fetch tasks with scripted phase experts, MuJoCo state cloning and a
``success`` task metric. MuJoCo and gymnasium-robotics are an optional extra; nothing here imports
them until an env is made: without them ``gymnasium.make`` raises an ``ImportError`` that names
``pip install "dagger-gym[mujoco]"``.

The family's files by role (see ``docs/adding-a-task.md``): no dynamics and no render of its
own, since the tasks are gymnasium-robotics' (its MuJoCo model and its renderer, unchanged);
task: :mod:`~dagger_gym.envs.fetch.env` (what dagger-gym adds: the step count, cloning and
``task_metrics``, mixed into gymnasium-robotics' classes); expert:
:mod:`~dagger_gym.envs.fetch.expert`; the ids in :mod:`~dagger_gym.envs.fetch.registration`.
"""
