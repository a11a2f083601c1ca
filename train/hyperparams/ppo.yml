# PPO hyperparameters in the RL Zoo's format (rl_zoo3 train --algo ppo --conf-file ...).
# Keys are env ids; "<env id>-residual" is used by `legged-train --residual` (residual_scale is
# this suite's key, not the Zoo's); ids without an entry use "default" / "default-residual".
default: &default
  normalize: true
  n_envs: 4
  policy: 'MlpPolicy'
  n_timesteps: !!float 2e5
  n_steps: 512
  batch_size: 128
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-0.5, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

default-residual: &default-residual
  <<: *default
  residual_scale: 0.3
  policy_kwargs: "dict(log_std_init=-1.0, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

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
