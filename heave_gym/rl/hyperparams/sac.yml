# SAC hyperparameters for heave-gym, in the RL Baselines3 Zoo layout (env id → keys the zoo
# reads: n_timesteps, policy, n_envs, policy_kwargs as a string, then the algorithm's kwargs).
# `heave-gym train --algo sac` reads this file; the zoo reads it unchanged with
#   python -m rl_zoo3.train --algo sac --env HeaveComp-v0 --gym-packages heave_gym --conf-file heave_gym/rl/hyperparams/sac.yml
HeaveComp-v0:
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  n_envs: 4
  learning_rate: !!float 3e-4
  buffer_size: 300000
  batch_size: 256
  gamma: 0.95
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  learning_starts: 2000
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[256, 256], log_std_init=-1.0)"
