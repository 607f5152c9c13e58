# PPO hyperparameters for heave-gym, RL Baselines3 Zoo layout (see sac.yml).
HeaveComp-v0:
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  n_envs: 8
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.95
  gae_lambda: 0.9
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[256, 256], log_std_init=-1.0)"
