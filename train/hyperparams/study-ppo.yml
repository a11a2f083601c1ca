# PPO of the learning study (reports/study), in the RL Zoo's format; no n_timesteps: each cell of
# the grid gives its budget (./tasks.sh study).
#
# From scratch and BC-initialized: the PPO paper's MuJoCo settings (Schulman et al., "Proximal
# Policy Optimization Algorithms", 2017, Table 3: 2048 steps per update, Adam 3e-4, 10 epochs,
# minibatch 64, discount 0.99, GAE 0.95, clip 0.2; two hidden layers of 64 tanh units, a
# state-independent log std starting at 0), which are also SB3's PPO defaults, with observation
# and reward normalization as the RL Zoo's MuJoCo entries use. One departure, for this CPU: the
# 2048 steps are collected by 4 envs of 512 steps (the paper: one actor of 2048), one policy
# forward pass for four env steps; measured on RaibertHopper-v0 and Gymnasium's Hopper-v5 (8192
# steps, one torch thread, CPU seconds): 507 steps/s with one env, 747-762 with four. One entry
# for every robot: nothing was tuned.
#
# Residual: the same settings, the residual scale 0.3 of the suite's default-residual entry, a
# zero residual at the start (residual_zero_init), 20k steps of critic warm-up with the policy
# held (critic_warmup_steps), and exploration noise log std -1.5 (0.22 of the action range before
# the 0.3 scale); the early-dip measurement that chose them is in reports/study/residual_start.md.
default: &scratch
  normalize: true
  n_envs: 4
  policy: 'MlpPolicy'
  n_steps: 512
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=0.0, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

default-residual:
  <<: *scratch
  residual_scale: 0.3
  residual_zero_init: true
  critic_warmup_steps: 20000
  policy_kwargs: "dict(log_std_init=-1.5, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"
