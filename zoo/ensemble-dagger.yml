# EnsembleDAgger (Menda et al. 2019): keys are constructor arguments of dagger_gym.trainers.EnsembleDAgger, plus policy,
# n_timesteps (env steps) and env_kwargs. Round 1 is the expert's demonstrations; later rounds the
# learner drives and the expert takes over where the gate fires (README, "Ask the expert only
# where it matters").
default:
  policy: MlpPolicy
  n_timesteps: !!float 1e4
  steps_per_round: 1000

CartPole-v1:
  policy: MlpPolicy
  n_timesteps: 3000
  steps_per_round: 500
  n_eval_episodes: 10
  learner_kwargs:
    gradient_steps: 500

# The kart (reference Figure 7's task): steering in [-1, 1]; the benchmark's settings
# (benchmarks/query_efficiency.py): rounds of 250 steps, an MLP on the pixels, laps of another
# track for evaluation.
DaggerGym/Kart-v0:
  policy: MlpPolicy
  policy_kwargs: {net_arch: [64, 64]}
  n_timesteps: 2000
  steps_per_round: 250
  n_eval_episodes: 3
  eval_env_kwargs: {track_seed: 7}
  learner_kwargs: {gradient_steps: 500, batch_size: 128}
  return_best: false
  gate: 0.25

# Platformer (reference Figure 8's task): the 4 buttons (MultiBinary).
DaggerGym/Platformer-v0:
  env_kwargs: {enemy_features: true}
  policy: MlpPolicy
  n_timesteps: 20000
  steps_per_round: 2000
  n_eval_episodes: 10
  learner_kwargs: {gradient_steps: 1000, batch_size: 256}

# Highway (the [highway] extra): Discrete(5) meta-actions.
DaggerGym/Highway-v0:
  policy: MlpPolicy
  n_timesteps: 3000
  steps_per_round: 300
  n_eval_episodes: 5
  learner_kwargs: {gradient_steps: 500}

# The quadrotor forest (the [mujoco] extra): 21 lateral classes, as DAgger's entry.
DaggerGym/QuadrotorForest-v0:
  policy: MlpPolicy
  env_kwargs: {discrete_lateral: 21}
  policy_kwargs: {net_arch: [128, 128]}
  n_timesteps: 4000
  steps_per_round: 500
  n_eval_episodes: 10
  learner_kwargs: {gradient_steps: 500, batch_size: 64}
  return_best: false

# Fetch PickAndPlace (the [mujoco] extra): Dict observations (MultiInputPolicy).
DaggerGym/FetchPickAndPlace-v0:
  policy: MultiInputPolicy
  policy_kwargs: {net_arch: [256, 256]}
  n_timesteps: 8000
  steps_per_round: 500
  n_eval_episodes: 20
  learner_kwargs: {gradient_steps: 500, batch_size: 128}
  return_best: false
  gate: 0.25
