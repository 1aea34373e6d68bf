# HG-DAgger (human-gated DAgger, Kelly et al. 2019): keys are constructor arguments of
# dagger_gym.trainers.HGDAgger, plus policy, n_timesteps (env steps) and env_kwargs. With the
# shipped (non-human) experts the gate is the discrepancy rule: the expert takes over where its
# action differs from the learner's by more than `gate` (see trainers/hg_dagger.py); with
# `dagger-gym play --algo hg-dagger` the human takes over by holding space.
default:
  policy: MlpPolicy
  n_timesteps: !!float 1e4
  steps_per_round: 1000
  first_round: expert

CartPole-v1:
  policy: MlpPolicy
  n_timesteps: 2000
  steps_per_round: 250
  n_eval_episodes: 10
  learner_kwargs:
    gradient_steps: 500

Pendulum-v1:
  policy: MlpPolicy
  n_timesteps: 12000
  steps_per_round: 2000
  gate: 0.25
  n_eval_episodes: 10
  learner_kwargs:
    gradient_steps: 2000

MountainCarContinuous-v0:
  policy: MlpPolicy
  n_timesteps: 6000
  steps_per_round: 1000

# The kart (reference Figure 7's task): steering in [-1, 1] at 5 Hz, about 1,000 steps a lap.
DaggerGym/Kart-v0:
  policy: MlpPolicy
  n_timesteps: 20000
  steps_per_round: 1000
  gate: 0.25
  n_eval_episodes: 5
