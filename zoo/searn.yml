# SEARN (reference §3.4): keys are constructor arguments of dagger_gym.trainers.SEARN, plus
# policy, n_timesteps and env_kwargs. Discrete action spaces only.
default:
  policy: MlpPolicy
  n_timesteps: !!float 1e4
  steps_per_round: 1000
  alpha: 0.1
  cost_estimate: rollout

CartPole-v1:
  policy: MlpPolicy
  n_timesteps: 1500
  steps_per_round: 500
  alpha: 0.5
  # rollouts of 500-step episodes for every visited state are dear: the cheap costs (0 for
  # the expert's action, 1 for the others); use cost_estimate=rollout with rollout_horizon=50
  # and rollout_fraction=0.2 for cost-to-go estimates.
  cost_estimate: expert
  n_eval_episodes: 5
  learner_kwargs:
    gradient_steps: 500

# Handwriting (reference Figure 12: SEARN with alpha 1, 0.8 and 0.1). For the Hamming loss
# the cost-to-go of a letter under the expert is 1 if it is wrong, 0 if right: the cheap costs.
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
  alpha: 0.8
  cost_estimate: expert
  learner_kwargs: {gradient_steps: 2000, batch_size: 256}   # fitted on each round's data

DaggerGym/Handwriting-v0@alpha1:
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
  alpha: 1.0
  cost_estimate: expert
  learner_kwargs: {gradient_steps: 2000, batch_size: 256}   # fitted on each round's data

DaggerGym/Handwriting-v0@alpha0.8:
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
  alpha: 0.8
  cost_estimate: expert
  learner_kwargs: {gradient_steps: 2000, batch_size: 256}   # fitted on each round's data

DaggerGym/Handwriting-v0@alpha0.1:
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
  cost_estimate: expert
  learner_kwargs: {gradient_steps: 2000, batch_size: 256}   # fitted on each round's data

# Platformer (reference Figure 8: SEARN alpha 1 and 0.4). SEARN needs Discrete actions: the env's
# discrete_buttons=True gives the 8 button combinations the planner searches. The cheap costs
# (0 for the expert's combination, 1 for the others): rollouts would call the planner at every
# simulated step (8 actions x 21 steps per sampled state, ~1-3 ms a label), far over budget.
# One linear SVM per button combination; @mlp (alpha 0.4) and @alpha1-mlp: the MLP of
# zoo/dagger.yml's @mlp.
DaggerGym/Platformer-v0: &platformer
  env_kwargs: {discrete_buttons: true, enemy_features: true}
  n_envs: 8
  policy: LinearPolicy
  policy_kwargs: {loss: hinge, l2: 1.0e-4}
  learning_rate: 0.005
  steps_per_round: 5000
  n_timesteps: 100000
  alpha: 0.4
  cost_estimate: expert
  n_eval_episodes: 40
  return_best: false
  learner_kwargs: {gradient_steps: 1000, batch_size: 256}

DaggerGym/Platformer-v0@alpha1:
  <<: *platformer
  alpha: 1.0

DaggerGym/Platformer-v0@alpha0.4:
  <<: *platformer

DaggerGym/Platformer-v0@mlp: &platformer-mlp
  <<: *platformer
  policy: MlpPolicy
  policy_kwargs: {net_arch: [128, 128]}
  learning_rate: 0.003
  learner_kwargs: {gradient_steps: 300, batch_size: 256}

DaggerGym/Platformer-v0@alpha1-mlp:
  <<: *platformer-mlp
  alpha: 1.0

DaggerGym/Platformer-v0@alpha0.4-mlp:
  <<: *platformer-mlp

# Kart: SEARN needs Discrete actions, so the steering is 7 values in [-1, 1]; a ridge
# classifier on the pixels (lambda 1e-3) per round, on the expert's 0/1 costs (rollout costs
# of 7 actions at every state would cost about 150 simulated steps per step).
DaggerGym/Kart-v0:
  policy: LinearPolicy
  policy_kwargs: {loss: ridge, l2: 1.0e-3}   # mean squared error + 1e-3 ||W||^2 on pixels in [0, 1]
  round_ends: episode
  steps_per_round: 2000       # a cap: the round ends at the lap, about 1,000 steps
  n_timesteps: 20000          # about 20 laps
  n_eval_episodes: 10         # laps from fixed start seeds, the same every round
  return_best: false
  env_kwargs: {discrete_steering: 7}
  alpha: 0.4
  cost_estimate: expert
  learner: convex_ftl
  learner_kwargs: {fit_on: round}

# Highway (highway-env, the [highway] extra; already Discrete(5)). The one task here where
# rollout costs are affordable and tell something the 0/1 costs do not: a collision ends the
# episode and forfeits the rest of the reward. Rollouts of 4 decisions (4 s) from one state in 5:
# 0.2 x 5 actions x 5 steps = 5 simulated steps per step, about 2 minutes at ~70 steps/s.
DaggerGym/Highway-v0:
  policy: MlpPolicy
  n_timesteps: 1500
  steps_per_round: 300
  alpha: 0.4
  cost_estimate: rollout
  rollout_horizon: 4
  rollout_fraction: 0.2
  n_eval_episodes: 5
  learner_kwargs: {gradient_steps: 500}
