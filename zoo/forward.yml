# Forward training (reference §4.1): keys are constructor arguments of
# dagger_gym.trainers.ForwardTraining, plus policy, n_timesteps (env steps, roll-ins included)
# and env_kwargs. steps_per_round counts labels per round; training ends after the last block.
default:
  policy: MlpPolicy
  n_timesteps: !!float 1e6
  steps_per_round: 500
  steps_per_policy: 50

CartPole-v1:
  policy: MlpPolicy
  n_timesteps: 100000
  steps_per_round: 250
  steps_per_policy: 50
  n_eval_episodes: 5
  learner_kwargs:
    gradient_steps: 300

# Every entry gives the horizon T (the DaggerGym tasks register their max_episode_steps too, the
# default T). B blocks cost about steps_per_round x B (B + 1) / 2 env steps,
# and a block is only reached by episodes that last that long: T is an episode's usual length.

# Kart (reference Figure 7's task): T = 1,000 steps, a clean lap; 5 blocks of 200 steps (40 s,
# about 320 m of track), 2,000 labels (10 episodes) per block, so 2,000 x 5 x 6 / 2 = 30,000
# env steps. Each block's ridge regression on the pixels (lambda 1e-3) is fitted exactly on its
# round's data; 10 blocks of 1,000 labels fell twice as often (6.7 falls a lap against 3 at the
# end on 3 laps, seed 0), each regression having half the data. Steps past T (after falls) use block 5.
DaggerGym/Kart-v0:
  policy: LinearPolicy
  policy_kwargs: {loss: ridge, l2: 1.0e-3}   # mean squared error + 1e-3 ||W||^2 on pixels in [0, 1]
  horizon: 1000
  steps_per_policy: 200
  steps_per_round: 2000
  n_timesteps: 33000          # 30,000 needed, with room for episodes cut short
  n_eval_episodes: 10         # laps from fixed start seeds, the same every round
  learner: convex_ftl
  learner_kwargs: {fit_on: round}

# Platformer (reference Figure 8's task): the expert clears a stage in about 135 decisions (of
# max_steps 300), so T = 120 keeps every block reachable: 6 blocks of 20 decisions (4 s), 1,500
# labels (75 episodes) each, 1,500 x 6 x 7 / 2 = 31,500 env steps; the last block plays on to
# the goal. One linear SVM per button (hinge, lambda 1e-4), as the reference's.
DaggerGym/Platformer-v0:
  env_kwargs: {enemy_features: true}
  policy: LinearPolicy
  policy_kwargs: {loss: hinge, l2: 1.0e-4}
  learning_rate: 0.005
  horizon: 120
  steps_per_policy: 20
  steps_per_round: 1500
  n_timesteps: 40000          # 31,500 needed, with room for roll-ins that die early
  n_eval_episodes: 20         # held-out stages, the same every round
  learner_kwargs: {gradient_steps: 1000, batch_size: 256}   # each block on its round's data

# Highway (highway-env, the [highway] extra): T = 30 decisions (the 30-s episode), 3 blocks of
# 10, 300 labels (30 episodes) per block: 300 x 3 x 4 / 2 = 1,800 env steps, about 30 s at
# highway-env's ~70 steps/s.
DaggerGym/Highway-v0:
  policy: MlpPolicy
  horizon: 30
  steps_per_policy: 10
  steps_per_round: 300
  n_timesteps: 2000           # 1,800 needed, with room for episodes ended by a collision
  n_eval_episodes: 5
  learner_kwargs: {gradient_steps: 500}
