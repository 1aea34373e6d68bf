# DAgger for inverse optimal control with unknown dynamics (reference Algorithm 5.4, §5.3):
# each round runs the policy IOC found in the learned model, adds its transitions to the model's
# data (Dirichlet counts per terrain and action) and re-solves IOC. Keys are constructor arguments of dagger_gym.trainers.DAggerIOC, plus policy (the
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
