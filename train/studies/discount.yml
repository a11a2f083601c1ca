# Does the discount's horizon hold RABBIT back? (the learning study's diagnosis of RabbitRun-v0.)
# Every cell of the main grid discounts by 0.99 per control step, with GAE lambda 0.95 (the PPO
# paper's MuJoCo settings, train/hyperparams/study-ppo.yml): a horizon of 1/(1 - 0.99) = 100
# steps, which is 1 s of RaibertHopper-v0 (100 Hz), 0.5 s of the quadruped (200 Hz) and 0.2 s of
# RabbitRun-v0 (500 Hz), less than one of RABBIT's running strides. Here RABBIT's residual and
# scratch PPO train with the hopper's horizons in seconds: gamma 0.99^(1/5) = 0.998 and lambda
# 0.95^(1/5) = 0.99 per 2 ms step; the rest is the main grid's cell. The baseline is the main
# grid's cells of RabbitRun-v0 (scratch: its first 300k steps, its learning rate constant). Run
# from the grid's worktree (its experts; see reports/study/report.md) and report:
#   legged-sweep --grid train/studies/discount.yml --output results/discount --num-cpus 2
#   python -m legged_envs.train.study_report --runs reports/study/discount/runs reports/study/runs \
#     --grid train/studies/discount.yml --output reports/study/discount --baseline --expert-actions float64
env_kwargs:
  command_resample_interval: 2.0
cells:
  - {env: RabbitRun-v0, algo: ppo, variant: residual, seeds: [0, 1, 2], timesteps: 300000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml, tag: horizon1s,
     set: {gamma: 0.998, gae_lambda: 0.99}}
  - {env: RabbitRun-v0, algo: ppo, variant: scratch, seeds: [0, 1, 2], timesteps: 300000,
     eval_freq: 20000, hyperparams: ../hyperparams/study-ppo.yml, tag: horizon1s,
     set: {gamma: 0.998, gae_lambda: 0.99}}
