# IOC in a model of the demonstrations' transitions only (reference §5.3's batch
# baseline): its rounds run its policy but never learn from it. Keys are constructor arguments of dagger_gym.trainers.BatchIOC, plus policy (the
# IOC solver: maxent or margin), n_timesteps (transitions of the real system) and env_kwargs.

default:
  policy: maxent
  n_timesteps: 2400
  transitions_per_round: 400
  n_demonstrations: 100
  l2: 0.1

# The rover on overhead maps: 10 training sites; new sites (split test) score the policy.
DaggerGym/Rover-v0:
  policy: maxent
  n_timesteps: 2400
  transitions_per_round: 400
  n_demonstrations: 100
  l2: 0.1
