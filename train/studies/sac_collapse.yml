# Why does residual SAC leave its expert on the hopper? (the learning study's diagnosis of its
# sac_residual miss.) reports/study/sac_probe.md (python -m legged_envs.train.critic_probe) finds the
# three runs' final actors standing still (their episodes end "stopped_running" at step 101, return
# per step about the expert's) while their critics rank that residual above the expert's action:
# at 100 Hz control, discount 0.99 looks about 1 s ahead, as long as the stall rule
# (stopped_running_time 1 s) lets a stand last, so the critic barely sees what stopping costs.
# Two tests of that reading, each the main grid's cell (train/hyperparams/study-sac.yml) but for one
# thing: the discount 0.999 (10 s ahead), and the stall rule off. 40k steps, not the cell's 100k: the
# main grid's runs leave the expert between the evaluations at 10k and 20k steps (all three robots),
# so 40k shows whether either change keeps them on it, at 0.4 of the cost (residual SAC is the
# grid's dearest method, about 20 steps/s a worker here); checkpoints every 20k. Run and report:
#   legged-sweep --grid train/studies/sac_collapse.yml --output results/sac_collapse --num-cpus 2
#   python -m legged_envs.train.study_report --runs reports/study/sac_collapse/runs reports/study/runs \
#     --grid train/studies/sac_collapse.yml --output reports/study/sac_collapse --baseline --expert-actions float64
#   python -m legged_envs.train.critic_probe reports/study/sac_collapse/runs/* --output reports/study/sac_collapse/probe.md
env_kwargs:
  command_resample_interval: 2.0
cells:
  - {env: RaibertHopper-v0, algo: sac, variant: residual, seeds: [0, 1, 2], timesteps: 40000,
     eval_freq: 10000, save_freq: 20000, hyperparams: ../hyperparams/study-sac.yml, tag: gamma999,
     set: {gamma: 0.999}}
  - {env: RaibertHopper-v0, algo: sac, variant: residual, seeds: [0, 1, 2], timesteps: 40000,
     eval_freq: 10000, save_freq: 20000, hyperparams: ../hyperparams/study-sac.yml, tag: stalloff,
     env_kwargs: {stopped_running_time: null}}
