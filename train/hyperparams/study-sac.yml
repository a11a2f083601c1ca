# SAC of the learning study (reports/study), residual only, in the RL Zoo's format; no
# n_timesteps: the grid gives the budget (100k steps; SAC trains at about 100 steps/s on this
# machine's CPU, a tenth of PPO, so its cells are smaller: said in the report).
#
# SB3's SAC defaults as the RL Zoo's MuJoCo entries use them (Haarnoja et al. 2018's settings:
# Adam 3e-4, batch 256, tau 0.005, discount 0.99, automatic entropy, two hidden layers of 256),
# the replay buffer sized to the budget, observations and rewards normalized as the suite's SAC
# entries are. Residual: the suite's scale 0.3, a zero mean residual and a small state-dependent
# log std (-3, SB3's log_std_init) at the start, no random-action phase (learning_starts 0: the
# random actions of the Zoo's learning_starts would be full-range residuals), and instead 10k steps
# of critic warm-up with the actor and the entropy coefficient held.
default-residual:
  normalize: true
  n_envs: 1
  policy: 'MlpPolicy'
  learning_starts: 0
  buffer_size: 100000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  learning_rate: !!float 3e-4
  train_freq: 1
  gradient_steps: 1
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[256, 256], log_std_init=-3.0)"
  residual_scale: 0.3
  residual_zero_init: true
  critic_warmup_steps: 10000
