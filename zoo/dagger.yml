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

# Highway (highway-env, the [highway] extra): 1 decision per second, 30-s episodes; the env runs
# at about 70 steps/s, so a round is a few minutes of simulated traffic.
DaggerGym/Highway-v0:
  policy: MlpPolicy
  n_timesteps: 3000
  steps_per_round: 300
  n_eval_episodes: 5
  learner_kwargs: {gradient_steps: 500}

# Platformer (reference Figure 8, Super Mario Bros): one linear SVM per button (hinge, lambda
# 1e-4, trained by minibatch gradient steps as the reference's SGD); 20 rounds of 5,000 samples
# as the reference, 8 stages side by side. D0 (beta_i = 0^(i-1), the indicator) here; D0.5 and
# D0.9 are @d05 and @d09. @mlp, @d05-mlp, @d09-mlp fit an MLP (128x128) on the same features
# instead (benchmarks/figure8_platformer.py --policy mlp: no better for DAgger, better for BC).
DaggerGym/Platformer-v0: &platformer
  env_kwargs: {enemy_features: true}
  n_envs: 8                   # 8 stages side by side: one forward pass per step of all of them
  policy: LinearPolicy
  policy_kwargs: {loss: hinge, l2: 1.0e-4}
  learning_rate: 0.005
  steps_per_round: 5000
  n_timesteps: 100000
  beta_schedule: indicator
  n_eval_episodes: 40         # held-out stages, the same every round
  return_best: false
  learner_kwargs: {gradient_steps: 1000, batch_size: 256}   # warm-started FTL

DaggerGym/Platformer-v0@d05:
  <<: *platformer
  beta_schedule: "exponential:0.5"

DaggerGym/Platformer-v0@d09:
  <<: *platformer
  beta_schedule: "exponential:0.9"

DaggerGym/Platformer-v0@mlp: &platformer-mlp
  <<: *platformer
  policy: MlpPolicy
  policy_kwargs: {net_arch: [128, 128]}
  learning_rate: 0.003
  learner_kwargs: {gradient_steps: 300, batch_size: 256}

DaggerGym/Platformer-v0@d05-mlp:
  <<: *platformer-mlp
  beta_schedule: "exponential:0.5"

DaggerGym/Platformer-v0@d09-mlp:
  <<: *platformer-mlp
  beta_schedule: "exponential:0.9"

# Kart (reference Figure 7, "DAgger"): beta_i = I(i = 1); a ridge regression on the pixels of
# the 25x19 image (lambda 1e-3), refitted exactly on the aggregated laps; a round is a lap.
DaggerGym/Kart-v0:
  policy: LinearPolicy
  policy_kwargs: {loss: ridge, l2: 1.0e-3}   # mean squared error + 1e-3 ||W||^2 on pixels in [0, 1]
  round_ends: episode
  steps_per_round: 2000       # a cap: the round ends at the lap, about 1,000 steps
  n_timesteps: 20000          # about 20 laps
  n_eval_episodes: 10         # laps from fixed start seeds, the same every round
  return_best: false
  beta_schedule: indicator
  learner: convex_ftl

# Fetch (gymnasium-robotics 1.4.2, the [mujoco] extra): Dict observations as they are
# (MultiInputPolicy), 50-step episodes, the scripted phase expert. PickAndPlace, seed 0
# (benchmarks/fetch_pick_and_place.py): DAgger 0.90 success at 7,000 labels, 0.95 at 20,000.
DaggerGym/FetchReach-v0:
  policy: MultiInputPolicy
  n_timesteps: 2000
  steps_per_round: 500
  n_eval_episodes: 10
  learner_kwargs: {gradient_steps: 500}

DaggerGym/FetchPush-v0:
  policy: MultiInputPolicy
  n_timesteps: 20000
  steps_per_round: 1000
  n_eval_episodes: 20
  policy_kwargs: {net_arch: [256, 256]}
  learner_kwargs: {gradient_steps: 1000, batch_size: 256}

DaggerGym/FetchPickAndPlace-v0:
  policy: MultiInputPolicy
  n_timesteps: 20000
  steps_per_round: 1000
  n_eval_episodes: 20
  policy_kwargs: {net_arch: [256, 256]}
  learner_kwargs: {gradient_steps: 1000, batch_size: 256}



# Quadrotor (MuJoCo, the [mujoco] extra). The forest (reference §5.5, Ross et al. ICRA 2013):
# rangefinders and the drone's own state -> lateral velocity; benchmarks/quadrotor_forest.py
# measured these settings. Hover and waypoints reuse them, untuned.
DaggerGym/QuadrotorForest-v0:
  policy: MlpPolicy
  env_kwargs: {discrete_lateral: 21}   # a classifier picks a side of a tree (see the benchmark)
  policy_kwargs: {net_arch: [256, 256]}
  steps_per_round: 2000
  n_timesteps: 20000
  beta_schedule: indicator
  learning_rate: 0.001
  learner_kwargs: {gradient_steps: 2000, batch_size: 64}
  n_eval_episodes: 30
  return_best: false

DaggerGym/QuadrotorHover-v0:
  policy: MlpPolicy
  policy_kwargs: {net_arch: [256, 256]}
  steps_per_round: 2000
  n_timesteps: 20000
  beta_schedule: indicator
  learning_rate: 0.001
  learner_kwargs: {gradient_steps: 2000, batch_size: 64}
  n_eval_episodes: 10

DaggerGym/QuadrotorWaypoints-v0:
  policy: MlpPolicy
  policy_kwargs: {net_arch: [256, 256]}
  steps_per_round: 2000
  n_timesteps: 20000
  beta_schedule: indicator
  learning_rate: 0.001
  learner_kwargs: {gradient_steps: 2000, batch_size: 64}
  n_eval_episodes: 10

# Point clouds (reference Table 1, §4.2): an episode is inference on one scene, 3 passes over its
# 2,000 points; the policy is the inference machine's logistic classifier, exact FTL (Algorithm
# 4.2 with Theorem 4.3's learner). The batched machines: benchmarks/table1_pointcloud.py.
DaggerGym/PointCloud-v0:
  policy: LinearPolicy
  policy_kwargs: {loss: logistic, l2: 1.0e-4}
  learner: convex_ftl
  learner_kwargs: {max_iter: 60, chunk_size: 65536}
  env_kwargs: {split: train}
  eval_env_kwargs: {split: val}
  steps_per_round: 6000        # one scene: 3 passes over 2,000 points
  n_timesteps: 48000           # 8 rounds
  n_eval_episodes: 2
  n_eval_envs: 1
