# Batch subspace identification (reference §5.2): every transition from the exploration
# distribution over histories. The model is a linear information state of the last `past` observations
# and actions (chosen by the SVD of the past-future cross-covariance over `future` steps), a
# linear model of it, and LQR in it; the controller is recurrent (predict(obs, state,
# episode_start)). Keys are constructor arguments of dagger_gym.trainers.BatchSubspaceID, plus
# policy (the model class: SubspaceModel), n_timesteps (transitions collected) and env_kwargs.
# Exploration: en (the expert with noise in its controls), e, or t.

default:
  policy: SubspaceModel
  n_timesteps: 16000
  transitions_per_round: 1000
  exploration: en
  n_eval_episodes: 10
  model_kwargs: {past: 3, future: 3}

# Hover with the observation the state (a subspace model of a Markov observation works too).
DaggerGym/HelicopterHover-v0:
  policy: SubspaceModel
  n_timesteps: 16000
  transitions_per_round: 1000
  exploration: en
  n_eval_episodes: 10
  model_kwargs: {past: 1, future: 2}

# Hover with a one-step control delay, the pending control hidden: no state-based method flies.
DaggerGym/HelicopterHover-v0@hidden:
  policy: SubspaceModel
  n_timesteps: 16000
  transitions_per_round: 1000
  exploration: en
  n_eval_episodes: 10
  model_kwargs: {past: 3, future: 3}
  env_kwargs: {delay: 1, observe_pending: false}

# Hover seen by position and attitude sensors only (no velocities or rates), 0.5 mm / 0.5 mrad
# noise (a motion-capture system).
DaggerGym/HelicopterHover-v0@sensors:
  policy: SubspaceModel
  n_timesteps: 16000
  transitions_per_round: 1000
  exploration: en
  n_eval_episodes: 10
  model_kwargs: {past: 3, future: 3}
  env_kwargs: {observation: position_attitude, sensor_noise: 0.0005}
