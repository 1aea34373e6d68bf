# DAgger (reference Algorithm 4.1): keys are constructor arguments of dagger_gym.trainers.DAgger,
# plus policy, n_timesteps (expert labels collected) and env_kwargs.
default:
  policy: MlpPolicy
  n_timesteps: !!float 1e4
  steps_per_round: 1000
  beta_schedule: indicator

CartPole-v1:
  policy: MlpPolicy
  n_timesteps: 2000
  steps_per_round: 250
  beta_schedule: indicator
  n_eval_episodes: 10
  learner_kwargs:
    gradient_steps: 500

Pendulum-v1:
  policy: MlpPolicy
  n_timesteps: 12000
  steps_per_round: 2000
  beta_schedule: indicator
  n_eval_episodes: 10
  learner_kwargs:
    gradient_steps: 2000

MountainCar-v0:
  policy: MlpPolicy
  n_timesteps: 6000
  steps_per_round: 1000

MountainCarContinuous-v0:
  policy: MlpPolicy
  n_timesteps: 6000
  steps_per_round: 1000

Acrobot-v1:
  policy: MlpPolicy
  n_timesteps: 6000
  steps_per_round: 1000

# Handwriting (reference Figure 12; set DAGGER_GYM_OCR_DATA to ocr_letters.npz, see README).
DaggerGym/Handwriting-v0:
  policy: LinearPolicy        # the reference's linear SVM: the all-pairs reduction
  policy_kwargs: {loss: hinge_pairs, l2: 1.0e-6}
  learning_rate: 0.003
  env_kwargs: {history: 1, folds: [0, 1, 2, 3, 4, 5, 6, 7, 8]}
  eval_env_kwargs: {history: 1, folds: [9], word_order: sequential}
  n_envs: 8
  steps_per_round: 47000        # about one pass over the training words (folds 0-8) per round
  n_timesteps: 940000         # 20 rounds, as in the reference's Figure 12
  n_eval_episodes: all        # every word of the test fold, once
  n_eval_envs: 1
  return_best: false
  learner_kwargs: {gradient_steps: 2000, batch_size: 256}   # warm-started FTL

# Past the reference: an MLP on the pixels and the last two predicted letters.
DaggerGym/Handwriting-v0@mlp:
  policy: MlpPolicy
  policy_kwargs: {net_arch: [256, 256]}
  learner_kwargs: {gradient_steps: 2000, batch_size: 256}
  env_kwargs: {history: 2, folds: [0, 1, 2, 3, 4, 5, 6, 7, 8]}
  eval_env_kwargs: {history: 2, folds: [9], word_order: sequential}
  n_envs: 8
  steps_per_round: 47000        # about one pass over the training words (folds 0-8) per round
  n_timesteps: 940000         # 20 rounds, as in the reference's Figure 12
  n_eval_episodes: all        # every word of the test fold, once
  n_eval_envs: 1
  return_best: false
