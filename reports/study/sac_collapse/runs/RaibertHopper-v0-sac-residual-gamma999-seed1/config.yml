config_version: 1
env_id: RaibertHopper-v0
algo: sac
residual: true
residual_scale: 0.3
append_expert_action: false
env_kwargs: {command_resample_interval: 2.0}
seed: 1
n_envs: 1
vec_env: dummy
timesteps: 40000
eval_freq: 10000
eval_episodes: 5
save_freq: 20000
bc_init: false
bc: null
hyperparams: {normalize: true, n_envs: 1, policy: MlpPolicy, learning_starts: 0, buffer_size: 100000,
  batch_size: 256, gamma: 0.999, tau: 0.005, learning_rate: 0.0003, train_freq: 1,
  gradient_steps: 1, ent_coef: auto, policy_kwargs: 'dict(net_arch=[256, 256], log_std_init=-3.0)',
  residual_scale: 0.3, residual_zero_init: true, critic_warmup_steps: 10000, n_timesteps: 40000}
hyperparams_source: {file: train/hyperparams/study-sac.yml, key: default-residual}
