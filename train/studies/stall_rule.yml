# Does the stall rule shape what scratch PPO learns? (the learning study's one ablation of it.)
# RaibertHopper-v0 ends an episode as "stopped_running" after 1 s without a flight phase
# (stopped_running_time); scratch PPO with the shipped defaults sat at a forward shuffle ended by
# that rule for 200k steps before it began to hop. Here the same PPO (train/hyperparams/study-ppo.yml)
# trains and is evaluated with a 3 s limit and with the rule off; the baseline is the main grid's
# scratch cell (train/studies/learning.yml; its learning rate is constant, so its first 300k steps
# are these runs' budget). Run and report:
#   legged-sweep --grid train/studies/stall_rule.yml --output results/stall_rule --num-cpus 2
#   python -m legged_envs.train.study_report --runs reports/study/stall_rule/runs reports/study/runs \
#     --grid train/studies/stall_rule.yml --output reports/study/stall_rule --baseline --expert-actions float64
env_kwargs:
  command_resample_interval: 2.0
cells:
  - {env: RaibertHopper-v0, algo: ppo, variant: scratch, seeds: [0, 1, 2], timesteps: 300000,
     eval_freq: 20000, hyperparams: ../hyperparams/study-ppo.yml, tag: stall3s,
     env_kwargs: {stopped_running_time: 3.0}}
  - {env: RaibertHopper-v0, algo: ppo, variant: scratch, seeds: [0, 1, 2], timesteps: 300000,
     eval_freq: 20000, hyperparams: ../hyperparams/study-ppo.yml, tag: stalloff,
     env_kwargs: {stopped_running_time: null}}
