# How a residual run starts: the early dip of return (at 0, 10k, ..., 50k steps, relative to the
# expert at step 0) of residual PPO with the suite's earlier start (a random last layer, no
# warm-up, log std -1.0: the shipped default-residual entry) against a zero residual with and
# without 20k steps of critic warm-up (log std -1.5, the study's entry). Run as
#   legged-sweep --grid train/studies/residual_start.yml --output results/residual_start --num-cpus 2
# and reported by `python -m legged_envs.train.study_report --dip results/residual_start` into
# reports/study/residual_start.md.
env_kwargs:
  command_resample_interval: 2.0
set:
  policy_kwargs: "dict(log_std_init=-1.5, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"
cells:
  - {env: RaibertHopper-v0, algo: ppo, variant: residual, tag: random-start, seeds: [0, 1], timesteps: 50000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml,
     set: {residual_zero_init: false, critic_warmup_steps: 0,
           policy_kwargs: "dict(log_std_init=-1.0, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"}}
  - {env: RaibertHopper-v0, algo: ppo, variant: residual, tag: zero-start, seeds: [0, 1], timesteps: 50000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml, set: {critic_warmup_steps: 0}}
  - {env: RaibertHopper-v0, algo: ppo, variant: residual, tag: zero-warmup, seeds: [0, 1], timesteps: 50000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml}
  - {env: RabbitRun-v0, algo: ppo, variant: residual, tag: random-start, seeds: [0, 1], timesteps: 50000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml,
     set: {residual_zero_init: false, critic_warmup_steps: 0,
           policy_kwargs: "dict(log_std_init=-1.0, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"}}
  - {env: RabbitRun-v0, algo: ppo, variant: residual, tag: zero-start, seeds: [0, 1], timesteps: 50000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml, set: {critic_warmup_steps: 0}}
  - {env: RabbitRun-v0, algo: ppo, variant: residual, tag: zero-warmup, seeds: [0, 1], timesteps: 50000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml}
  - {env: QuadTrot-v0, algo: ppo, variant: residual, tag: random-start, seeds: [0, 1], timesteps: 50000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml,
     set: {residual_zero_init: false, critic_warmup_steps: 0,
           policy_kwargs: "dict(log_std_init=-1.0, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"}}
  - {env: QuadTrot-v0, algo: ppo, variant: residual, tag: zero-start, seeds: [0, 1], timesteps: 50000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml, set: {critic_warmup_steps: 0}}
  - {env: QuadTrot-v0, algo: ppo, variant: residual, tag: zero-warmup, seeds: [0, 1], timesteps: 50000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml}
