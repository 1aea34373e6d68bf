# Model compression by DAgger (reference §5.4): the system is a known simulator; each round runs
# the newest controller on it (with control noise), refits a time-varying linear model to every
# transition so far and solves TVLQR in it. Round 1 holds the task's first target control, as
# iLQR is started. No expert. Keys are constructor arguments of
# dagger_gym.trainers.DAggerModelCompression, plus policy (the model class), n_timesteps
# (simulator transitions) and env_kwargs.

default:
  policy: TimeVaryingLinearModel
  n_timesteps: 15000
  transitions_per_round: 1500
  n_eval_episodes: 10
  control_noise: 0.1
  model_kwargs: {smoothing: 5}

DaggerGym/HelicopterFunnel-v0:
  policy: TimeVaryingLinearModel
  n_timesteps: 15000
  transitions_per_round: 1500
  n_eval_episodes: 10
  control_noise: 0.1
  model_kwargs: {smoothing: 5}

# The funnel flown 1.5 times as fast (one revolution in 10 s, up to 6.3 m/s).
DaggerGym/HelicopterFunnel-v0@fast:
  policy: TimeVaryingLinearModel
  n_timesteps: 24000
  transitions_per_round: 1500
  n_eval_episodes: 10
  control_noise: 0.1
  model_kwargs: {smoothing: 5}
  env_kwargs: {revolution_time: 10.0}

# The same with a 3 m/s wind from the north.
DaggerGym/HelicopterFunnel-v0@fast_wind:
  policy: TimeVaryingLinearModel
  n_timesteps: 24000
  transitions_per_round: 1500
  n_eval_episodes: 10
  control_noise: 0.1
  model_kwargs: {smoothing: 5}
  env_kwargs: {revolution_time: 10.0, wind: [3.0, 0.0]}

# The quadrotor's waypoint course as a control task (MuJoCo, the [mujoco] extra; 450 steps).
DaggerGym/QuadrotorTracking-v0:
  policy: TimeVaryingLinearModel
  n_timesteps: 90000
  transitions_per_round: 4500
  n_eval_episodes: 5
  control_noise: 0.1
  model_kwargs: {smoothing: 5}
