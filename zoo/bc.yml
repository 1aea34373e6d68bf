# Behavioural cloning (supervised imitation, "Sup" in the reference's figures): keys are
# constructor arguments of dagger_gym.trainers.BC, plus policy, n_timesteps and env_kwargs.
default:
  policy: MlpPolicy
  n_timesteps: !!float 1e4
  rollout_steps: 1000

CartPole-v1:
  policy: MlpPolicy
  n_timesteps: 2000
  rollout_steps: 250
  n_eval_episodes: 10
  learner_kwargs:
    gradient_steps: 500

Pendulum-v1:
  policy: MlpPolicy
  n_timesteps: 12000
  rollout_steps: 2000
  n_eval_episodes: 10
  learner_kwargs:
    gradient_steps: 2000

MountainCar-v0:
  policy: MlpPolicy
  n_timesteps: 6000
  rollout_steps: 1000

MountainCarContinuous-v0:
  policy: MlpPolicy
  n_timesteps: 6000
  rollout_steps: 1000

Acrobot-v1:
  policy: MlpPolicy
  n_timesteps: 6000
  rollout_steps: 1000
