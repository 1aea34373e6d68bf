# Optimistic exploration for system identification in finite MDPs (reference Algorithms 5.1
# and 5.2, UCRL2's average-cost form): count transitions, plan the optimistic policy and model in
# L1 confidence sets, act greedily. Keys are constructor arguments of
# dagger_gym.trainers.OptimisticSysID, plus n_timesteps (steps of the chain). No expert is used.

default:
  n_timesteps: 20000
  delta: 0.05
  replan: doubling

# RiverSwim (Strehl & Littman 2008): the classic hard-exploration chain.
DaggerGym/RiverSwim-v0:
  n_timesteps: 20000
  delta: 0.05
  replan: doubling

DaggerGym/GridWorld-v0:
  n_timesteps: 20000
  delta: 0.05
  replan: doubling
