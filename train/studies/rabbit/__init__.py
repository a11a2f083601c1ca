"""RABBIT's studies and the offline design of its gaits ([Morris06]; the experts are
:mod:`legged_envs.baselines.rabbit`), each run as ``python -m legged_envs.train.studies.rabbit.<name>``:

* :mod:`~legged_envs.train.studies.rabbit.evaluate`: closed-loop runs of the running expert, the
  Sec. 4.4 table, pushes (the library the other studies, the tests and the suite's reports run on);
* :mod:`~legged_envs.train.studies.rabbit.poincare`: the Poincaré return map of the closed loop (Sec. 3.8);
* :mod:`~legged_envs.train.studies.rabbit.transitions`: resampled commands and speed steps;
* :mod:`~legged_envs.train.studies.rabbit.attribution`: each addition to [Morris06] on and off;
* :mod:`~legged_envs.train.studies.rabbit.timestep_check`: what the physics step changes;
* :mod:`~legged_envs.train.studies.rabbit.design_poincare`: the restricted Poincaré map of the design model;
* :mod:`~legged_envs.train.studies.rabbit.walking_report`, :mod:`~legged_envs.train.studies.rabbit.walk_run_report`:
  the walking gait and [Morris06] Sec. 5.2's walk-to-run experiment;
* the design tools, which write the data the experts load (``baselines/data/*.json``,
  ``assets/rabbit_*.json``): :mod:`~legged_envs.train.studies.rabbit.gait_design` (the running
  gaits), :mod:`~legged_envs.train.studies.rabbit.walking_design` (the walking gait),
  :mod:`~legged_envs.train.studies.rabbit.walk_run_design` (the walk-to-run transition) and
  :mod:`~legged_envs.train.studies.rabbit.launch_states` (``RabbitRun-v0``'s launch states from the
  gaits); the optimization problem the three designs share is
  :mod:`~legged_envs.train.studies.rabbit.gait_problem`.

The reports of the four tables' studies (``evaluate``, ``poincare``, ``transitions``) are
assemblies of several of their commands' outputs (``reports/rabbit/``): they print their tables.
"""
