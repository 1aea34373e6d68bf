# Forward training (reference §4.1): keys are constructor arguments of
# dagger_gym.trainers.ForwardTraining, plus policy, n_timesteps (env steps, roll-ins included)
# and env_kwargs. steps_per_round counts labels per round; training ends after the last block.
default:
  policy: MlpPolicy
  n_timesteps: !!float 1e6
  steps_per_round: 500
  steps_per_policy: 50

CartPole-v1:
  policy: MlpPolicy
  n_timesteps: 100000
  steps_per_round: 250
  steps_per_policy: 50
  n_eval_episodes: 5
  learner_kwargs:
    gradient_steps: 300
