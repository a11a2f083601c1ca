config_version: 1
env_id: RabbitRun-v0
algo: ppo
residual: false
residual_scale: null
append_expert_action: false
env_kwargs: {command_resample_interval: 2.0}
seed: 1
n_envs: 4
vec_env: dummy
timesteps: 300000
eval_freq: 20000
eval_episodes: 5
save_freq: 50000
bc_init: false
bc: null
hyperparams: {normalize: true, n_envs: 4, policy: MlpPolicy, n_steps: 512, batch_size: 64,
  n_epochs: 10, gamma: 0.998, gae_lambda: 0.99, learning_rate: 0.0003, clip_range: 0.2,
  ent_coef: 0.0, vf_coef: 0.5, max_grad_norm: 0.5, policy_kwargs: 'dict(log_std_init=0.0,
    ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)',
  n_timesteps: 300000}
hyperparams_source: {file: train/hyperparams/study-ppo.yml, key: default}
