# Behavioural cloning (supervised imitation, "Sup" in the reference's figures): keys are
# constructor arguments of dagger_gym.trainers.BC, plus policy, n_timesteps and env_kwargs.
default:
  policy: MlpPolicy
  n_timesteps: !!float 1e4
  steps_per_round: 1000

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
# "Supervised": the true previous letter in training; the model's own at test time.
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

# "No structure": the 128 pixels alone (DAgger and supervised coincide without history).
DaggerGym/Handwriting-v0@nostructure:
  policy: LinearPolicy        # the reference's linear SVM: the all-pairs reduction
  policy_kwargs: {loss: hinge_pairs, l2: 1.0e-6}
  learning_rate: 0.003
  env_kwargs: {history: 0, folds: [0, 1, 2, 3, 4, 5, 6, 7, 8]}
  eval_env_kwargs: {history: 0, folds: [9], word_order: sequential}
  n_envs: 8
  steps_per_round: 47000        # about one pass over the training words (folds 0-8) per round
  n_timesteps: 940000         # 20 rounds, as in the reference's Figure 12
  n_eval_episodes: all        # every word of the test fold, once
  n_eval_envs: 1
  return_best: false
  learner_kwargs: {gradient_steps: 2000, batch_size: 256}   # warm-started FTL

# Highway (highway-env, the [highway] extra): 1 decision per second, 30-s episodes; the env runs
# at about 70 steps/s, so a round is a few minutes of simulated traffic.
DaggerGym/Highway-v0:
  policy: MlpPolicy
  n_timesteps: 3000
  steps_per_round: 300
  n_eval_episodes: 5
  learner_kwargs: {gradient_steps: 500}

# Platformer (reference Figure 8, "Supervised"): the expert plays; one linear SVM per button;
# @mlp: the MLP of zoo/dagger.yml's @mlp.
DaggerGym/Platformer-v0: &platformer
  env_kwargs: {enemy_features: true}
  n_envs: 8
  policy: LinearPolicy
  policy_kwargs: {loss: hinge, l2: 1.0e-4}
  learning_rate: 0.005
  steps_per_round: 5000
  n_timesteps: 100000
  n_eval_episodes: 40         # held-out stages, the same every round
  return_best: false
  learner_kwargs: {gradient_steps: 1000, batch_size: 256}   # warm-started FTL

DaggerGym/Platformer-v0@mlp:
  <<: *platformer
  policy: MlpPolicy
  policy_kwargs: {net_arch: [128, 128]}
  learning_rate: 0.003
  learner_kwargs: {gradient_steps: 300, batch_size: 256}

# Kart (reference Figure 7, "Supervised"): the expert drives; a ridge regression on the pixels
# of the 25x19 image (lambda 1e-3, as the reference), refitted exactly on every lap so far.
DaggerGym/Kart-v0:
  policy: LinearPolicy
  policy_kwargs: {loss: ridge, l2: 1.0e-3}   # mean squared error + 1e-3 ||W||^2 on pixels in [0, 1]
  round_ends: episode
  steps_per_round: 2000       # a cap: the round ends at the lap, about 1,000 steps
  n_timesteps: 20000          # about 20 laps
  n_eval_episodes: 10         # laps from fixed start seeds, the same every round
  return_best: false
  learner: convex_ftl

# Kart, the control for SEARN's curve in Figure 7: supervised learning on SEARN's action space
# (7 steering values, a ridge classifier on the pixels, lambda 1e-3).
DaggerGym/Kart-v0@discrete:
  policy: LinearPolicy
  policy_kwargs: {loss: ridge, l2: 1.0e-3}
  env_kwargs: {discrete_steering: 7}
  round_ends: episode
  steps_per_round: 2000       # a cap: the round ends at the lap, about 1,000 steps
  n_timesteps: 20000          # about 20 laps
  n_eval_episodes: 10         # laps from fixed start seeds, the same every round
  return_best: false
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
  learning_rate: 0.001
  learner_kwargs: {gradient_steps: 2000, batch_size: 64}
  n_eval_episodes: 30
  return_best: false

DaggerGym/QuadrotorHover-v0:
  policy: MlpPolicy
  policy_kwargs: {net_arch: [256, 256]}
  steps_per_round: 2000
  n_timesteps: 20000
  learning_rate: 0.001
  learner_kwargs: {gradient_steps: 2000, batch_size: 64}
  n_eval_episodes: 10

DaggerGym/QuadrotorWaypoints-v0:
  policy: MlpPolicy
  policy_kwargs: {net_arch: [256, 256]}
  steps_per_round: 2000
  n_timesteps: 20000
  learning_rate: 0.001
  learner_kwargs: {gradient_steps: 2000, batch_size: 64}
  n_eval_episodes: 10

# Point clouds (reference Table 1, §4.2): an episode is inference on one scene, 3 passes over its
# 2,000 points; the expert labels every pass, so the logistic classifier only ever sees true
# neighbour labels (supervised). The batched machines: benchmarks/table1_pointcloud.py.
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
