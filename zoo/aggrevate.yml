# AggreVaTe (Ross & Bagnell 2014): keys are constructor arguments of
# dagger_gym.trainers.AggreVaTe, plus policy, n_timesteps (env steps) and env_kwargs.
default:
  policy: MlpPolicy
  n_timesteps: !!float 1e4
  steps_per_round: 1000
  sample_probability: 0.1

CartPole-v1:
  policy: MlpPolicy
  n_timesteps: 5000
  steps_per_round: 1000
  sample_probability: 0.1
  rollout_horizon: 100
  n_eval_episodes: 5
  learner_kwargs:
    gradient_steps: 300
