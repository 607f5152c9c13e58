# TD3 hyperparameters for heave-gym, RL Baselines3 Zoo layout (see sac.yml).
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
  noise_type: 'normal'
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[256, 256])"
