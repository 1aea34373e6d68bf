# SMILe (reference §4.1): keys are constructor arguments of dagger_gym.trainers.SMILe, plus
# policy, n_timesteps (expert labels collected) and env_kwargs.
default:
  policy: MlpPolicy
  n_timesteps: !!float 1e4
  steps_per_round: 1000
  alpha: 0.1

CartPole-v1:
  policy: MlpPolicy
  n_timesteps: 3000
  steps_per_round: 500
  alpha: 0.3
  n_eval_episodes: 5
  learner_kwargs:
    gradient_steps: 500

Pendulum-v1:
  policy: MlpPolicy
  n_timesteps: 12000
  steps_per_round: 2000
  alpha: 0.3
  learner_kwargs:
    gradient_steps: 2000

# Handwriting (reference Figure 12: Sm0.1).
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
  alpha: 0.1
  learner_kwargs: {gradient_steps: 2000, batch_size: 256}   # fitted on each round's data

# Platformer (reference Figure 8: SMILe alpha 0.1); each new policy fitted on its round's data.
# @mlp: the MLP of zoo/dagger.yml's @mlp.
DaggerGym/Platformer-v0: &platformer
  env_kwargs: {enemy_features: true}
  n_envs: 8
  policy: LinearPolicy
  policy_kwargs: {loss: hinge, l2: 1.0e-4}
  learning_rate: 0.005
  steps_per_round: 5000
  n_timesteps: 100000
  alpha: 0.1
  n_eval_episodes: 40
  return_best: false
  learner_kwargs: {gradient_steps: 1000, batch_size: 256}

DaggerGym/Platformer-v0@mlp:
  <<: *platformer
  policy: MlpPolicy
  policy_kwargs: {net_arch: [128, 128]}
  learning_rate: 0.003
  learner_kwargs: {gradient_steps: 300, batch_size: 256}

# Kart (reference Figure 7, "SMILe alpha 0.1"): each round's ridge regression on the pixels
# (lambda 1e-3) is fitted exactly on that round's lap alone, then mixed in.
DaggerGym/Kart-v0:
  policy: LinearPolicy
  policy_kwargs: {loss: ridge, l2: 1.0e-3}   # mean squared error + 1e-3 ||W||^2 on pixels in [0, 1]
  round_ends: episode
  steps_per_round: 2000       # a cap: the round ends at the lap, about 1,000 steps
  n_timesteps: 20000          # about 20 laps
  n_eval_episodes: 10         # laps from fixed start seeds, the same every round
  return_best: false
  alpha: 0.1
  learner: convex_ftl
  learner_kwargs: {fit_on: round}

# Highway (highway-env, the [highway] extra): DAgger's budget, 10 rounds of 300 decisions; alpha
# 0.3 as on CartPole, so that the expert's share while collecting falls to 0.7^10 = 3% within
# the 10 rounds (0.1 would leave it at 35%). Each round's MLP is fitted on that round alone.
DaggerGym/Highway-v0:
  policy: MlpPolicy
  n_timesteps: 3000
  steps_per_round: 300
  alpha: 0.3
  n_eval_episodes: 5
  learner_kwargs: {gradient_steps: 500}
