# The learning study's grid (issue: do learned policies beat the papers' controllers, and what
# does the expert save?), run by `./tasks.sh study` as
#   legged-sweep --grid train/studies/learning.yml --output results/study --num-cpus 2
# and reported by `python -m legged_envs.train.study_report` into reports/study/. Rerunning the command skips
# finished runs and resumes the rest from their checkpoints.
#
# Every run trains on the joystick task (the command resampled every 2 s) and is evaluated on
# the same task every eval_freq steps (5 episodes, the evaluation seeds fixed per run seed), step
# 0 included (a residual run's step 0 is its expert). The primary robots come first, each with
# its cells longest first, so that two workers stay busy; the secondary cells (residual PPO on
# the other gaits, 3 seeds) come after the primary grid.
env_kwargs:
  command_resample_interval: 2.0
cells:
  - {env: RaibertHopper-v0, algo: ppo, variant: scratch, seeds: [0, 1, 2, 3, 4], timesteps: 1000000,
     eval_freq: 20000, hyperparams: ../hyperparams/study-ppo.yml}
  - {env: RaibertHopper-v0, algo: sac, variant: residual, seeds: [0, 1, 2], timesteps: 100000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-sac.yml}
  - {env: RaibertHopper-v0, algo: ppo, variant: residual, seeds: [0, 1, 2, 3, 4], timesteps: 300000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml}
  - {env: RaibertHopper-v0, algo: ppo, variant: bc, seeds: [0, 1, 2, 3, 4], timesteps: 300000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml, set: {critic_warmup_steps: 20000}}

  - {env: RabbitRun-v0, algo: ppo, variant: scratch, seeds: [0, 1, 2, 3, 4], timesteps: 1000000,
     eval_freq: 20000, hyperparams: ../hyperparams/study-ppo.yml}
  - {env: RabbitRun-v0, algo: sac, variant: residual, seeds: [0, 1, 2], timesteps: 100000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-sac.yml}
  - {env: RabbitRun-v0, algo: ppo, variant: residual, seeds: [0, 1, 2, 3, 4], timesteps: 300000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml}
  - {env: RabbitRun-v0, algo: ppo, variant: bc, seeds: [0, 1, 2, 3, 4], timesteps: 300000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml, set: {critic_warmup_steps: 20000}}

  - {env: QuadTrot-v0, algo: ppo, variant: scratch, seeds: [0, 1, 2, 3, 4], timesteps: 1000000,
     eval_freq: 20000, hyperparams: ../hyperparams/study-ppo.yml}
  - {env: QuadTrot-v0, algo: sac, variant: residual, seeds: [0, 1, 2], timesteps: 100000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-sac.yml}
  - {env: QuadTrot-v0, algo: ppo, variant: residual, seeds: [0, 1, 2, 3, 4], timesteps: 300000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml}
  - {env: QuadTrot-v0, algo: ppo, variant: bc, seeds: [0, 1, 2, 3, 4], timesteps: 300000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml, set: {critic_warmup_steps: 20000}}

  - {env: QuadPace-v0, algo: ppo, variant: residual, seeds: [0, 1, 2], timesteps: 300000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml}
  - {env: QuadBound-v0, algo: ppo, variant: residual, seeds: [0, 1, 2], timesteps: 300000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml}
  - {env: QuadRun-v0, algo: ppo, variant: residual, seeds: [0, 1, 2], timesteps: 300000,
     eval_freq: 10000, hyperparams: ../hyperparams/study-ppo.yml}
