# TQC (sb3-contrib) hyperparameters in the RL Zoo's format; see ppo.yml for the keys.
default: &default
  normalize: true
  n_envs: 1
  policy: 'MlpPolicy'
  n_timesteps: !!float 2e5
  learning_starts: 5000
  buffer_size: 300000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  learning_rate: !!float 3e-4
  train_freq: 1
  gradient_steps: 1
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: "dict(net_arch=[256, 256], n_critics=2)"

default-residual: &default-residual
  <<: *default
  residual_scale: 0.3
  learning_starts: 1000

RaibertHopper-v0: *default
RaibertHopper-v0-residual: *default-residual
QuadTrot-v0: *default
QuadTrot-v0-residual: *default-residual
QuadPace-v0: *default
QuadPace-v0-residual: *default-residual
QuadBound-v0: *default
QuadBound-v0-residual: *default-residual
QuadRun-v0: *default
QuadRun-v0-residual: *default-residual
RabbitRun-v0: *default
RabbitRun-v0-residual: *default-residual
