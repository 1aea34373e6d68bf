"""A MuJoCo quadrotor: hover, waypoints, and flight through a forest from rangefinders (§5.5.1).

The family's files by role (see ``docs/adding-a-task.md``):

- dynamics: :mod:`~dagger_gym.envs.quadrotor.model` (the MJCF model),
  :mod:`~dagger_gym.envs.quadrotor.control` (geometric controller, rate loop) and
  :mod:`~dagger_gym.envs.quadrotor.sim` (MuJoCo stepping and state cloning);
- task: one module per env, as the tasks differ in everything but the drone:
  :mod:`~dagger_gym.envs.quadrotor.hover` (hover and waypoints) and
  :mod:`~dagger_gym.envs.quadrotor.forest`, on the bookkeeping they share in
  :mod:`~dagger_gym.envs.quadrotor.base`; the forest's action space is
  :mod:`~dagger_gym.envs.quadrotor.actions` (continuous or ``discrete_lateral``);
- expert: :mod:`~dagger_gym.envs.quadrotor.expert` (the geometric controller of hover and
  waypoints) and :mod:`~dagger_gym.envs.quadrotor.planner` (the forest's map and its lattice
  planner, kept together since the planner is a function of the map);
- render: :mod:`~dagger_gym.envs.quadrotor.render` (numpy drawings, no OpenGL);
- the ids in :mod:`~dagger_gym.envs.quadrotor.registration`.

Importing the envs needs MuJoCo (``pip install "dagger-gym[mujoco]"``);
:mod:`~dagger_gym.envs.quadrotor.registration` does not.
"""
