# RaibertHopper-v0: legged-tune --env RaibertHopper-v0 --algo ppo --trials 8 --timesteps 20000 --seeds 0 1 --eval-freq 10000 --eval-episodes 3 --confirm-seeds 100 101 --num-cpus 2 --output results/tune/RaibertHopper-v0-ppo --write train/hyperparams/ppo-tuned.yml
# objective (mean evaluation return after 20000 steps, seeds [0, 1], episodes 3): 144.03; the shipped entry: 138.68 (best of 8 trials)
RaibertHopper-v0:
  normalize: true
  n_envs: 4
  policy: MlpPolicy
  n_steps: 128
  batch_size: 32
  n_epochs: 5
  gamma: 0.98922
  gae_lambda: 0.92321
  learning_rate: 0.00044625
  clip_range: 0.3
  ent_coef: 0.020401
  vf_coef: 0.5
  max_grad_norm: 1.0381
  policy_kwargs: dict(log_std_init=-0.19624, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)

# RaibertHopper-v0-residual: legged-tune --env RaibertHopper-v0 --algo ppo --residual --trials 8 --timesteps 20000 --seeds 0 1 --eval-freq 10000 --eval-episodes 3 --confirm-seeds 100 101 --num-cpus 2 --output results/tune/RaibertHopper-v0-ppo-residual --write train/hyperparams/ppo-tuned.yml
# objective (mean evaluation return after 20000 steps, seeds [0, 1], episodes 3): 1297.26; the shipped entry: 1145.57 (best of 8 trials)
RaibertHopper-v0-residual:
  normalize: true
  n_envs: 4
  policy: MlpPolicy
  n_steps: 256
  batch_size: 64
  n_epochs: 1
  gamma: 0.99745
  gae_lambda: 0.94019
  learning_rate: 1.457e-05
  clip_range: 0.4
  ent_coef: 4.0729e-08
  vf_coef: 0.5
  max_grad_norm: 0.50107
  policy_kwargs: dict(log_std_init=-2.2063, ortho_init=True, net_arch=dict(pi=[256, 256], vf=[256, 256]), activation_fn=nn.Tanh)
  residual_scale: 0.1

# QuadTrot-v0: legged-tune --env QuadTrot-v0 --algo ppo --trials 8 --timesteps 20000 --seeds 0 1 --eval-freq 10000 --eval-episodes 3 --confirm-seeds 100 101 --num-cpus 2 --output results/tune/QuadTrot-v0-ppo --write train/hyperparams/ppo-tuned.yml
# objective (mean evaluation return after 20000 steps, seeds [0, 1], episodes 3): 120.67; the shipped entry: 92.60 (best of 8 trials)
QuadTrot-v0:
  normalize: true
  n_envs: 4
  policy: MlpPolicy
  n_steps: 256
  batch_size: 64
  n_epochs: 1
  gamma: 0.99745
  gae_lambda: 0.94019
  learning_rate: 1.457e-05
  clip_range: 0.4
  ent_coef: 4.0729e-08
  vf_coef: 0.5
  max_grad_norm: 0.50107
  policy_kwargs: dict(log_std_init=-2.2063, ortho_init=True, net_arch=dict(pi=[256, 256], vf=[256, 256]), activation_fn=nn.Tanh)

# QuadTrot-v0-residual: legged-tune --env QuadTrot-v0 --algo ppo --residual --trials 8 --timesteps 20000 --seeds 0 1 --eval-freq 10000 --eval-episodes 3 --confirm-seeds 100 101 --num-cpus 2 --output results/tune/QuadTrot-v0-ppo-residual --write train/hyperparams/ppo-tuned.yml
# objective (mean evaluation return after 20000 steps, seeds [0, 1], episodes 3): 2365.87; the shipped entry: 2103.91 (best of 8 trials)
QuadTrot-v0-residual:
  normalize: true
  n_envs: 4
  policy: MlpPolicy
  n_steps: 2048
  batch_size: 512
  n_epochs: 20
  gamma: 0.99725
  gae_lambda: 0.95582
  learning_rate: 0.00039223
  clip_range: 0.2
  ent_coef: 0.0011934
  vf_coef: 0.5
  max_grad_norm: 0.79313
  policy_kwargs: dict(log_std_init=-1.2274, ortho_init=True, net_arch=dict(pi=[64], vf=[64]), activation_fn=nn.ReLU)
  residual_scale: 0.2

# RabbitRun-v0: legged-tune --env RabbitRun-v0 --algo ppo --trials 8 --timesteps 20000 --seeds 0 1 --eval-freq 10000 --eval-episodes 3 --confirm-seeds 100 101 --num-cpus 2 --output results/tune/RabbitRun-v0-ppo --write train/hyperparams/ppo-tuned.yml
# objective (mean evaluation return after 20000 steps, seeds [0, 1], episodes 3): 487.32; the shipped entry: 435.28 (best of 8 trials)
RabbitRun-v0:
  normalize: true
  n_envs: 4
  policy: MlpPolicy
  n_steps: 128
  batch_size: 32
  n_epochs: 5
  gamma: 0.98922
  gae_lambda: 0.92321
  learning_rate: 0.00044625
  clip_range: 0.3
  ent_coef: 0.020401
  vf_coef: 0.5
  max_grad_norm: 1.0381
  policy_kwargs: dict(log_std_init=-0.19624, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)

# RabbitRun-v0-residual: legged-tune --env RabbitRun-v0 --algo ppo --residual --trials 8 --timesteps 20000 --seeds 0 1 --eval-freq 10000 --eval-episodes 3 --confirm-seeds 100 101 --num-cpus 2 --output results/tune/RabbitRun-v0-ppo-residual --write train/hyperparams/ppo-tuned.yml
# objective (mean evaluation return after 20000 steps, seeds [0, 1], episodes 3): 5476.38; the shipped entry: 5379.65 (best of 8 trials)
RabbitRun-v0-residual:
  normalize: true
  n_envs: 4
  policy: MlpPolicy
  n_steps: 2048
  batch_size: 128
  n_epochs: 20
  gamma: 0.99986
  gae_lambda: 0.98805
  learning_rate: 0.00020126
  clip_range: 0.4
  ent_coef: 7.2065e-07
  vf_coef: 0.5
  max_grad_norm: 0.79199
  policy_kwargs: dict(log_std_init=-0.96655, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)
  residual_scale: 0.3
