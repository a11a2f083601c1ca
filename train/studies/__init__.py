"""The studies: each a small module of its own questions on the one harness
(:mod:`legged_envs.train.studies.harness`: episodes -> ``results.json`` -> ``report.md``), run as
``python -m legged_envs.train.studies.<name>``. They need no learning library (the ``reports`` extra only).

* :mod:`~legged_envs.train.studies.paper_check`: the papers' controllers alone, on the papers' machines,
  beside the experts (:mod:`~legged_envs.train.studies.paper_configurations` holds those configurations,
  :mod:`~legged_envs.train.studies.neutral_point` the hopper's neutral-point measurement);
* :mod:`legged_envs.train.studies.quadruped`: the quadruped expert's long runs, heading, gaits, the bound's
  failure, the cost of transport, the gait choice and its margins.
* :mod:`legged_envs.train.studies.rabbit`: RABBIT's closed loop, Poincaré maps, speed changes, the
  additions one by one, the physics step, walking and the walk-to-run experiment, and the offline
  design of the gaits the experts load.

The folder also holds the learning study's grids (``learning.yml``, ``residual_start.yml``,
``stall_rule.yml``), package data read by ``legged-sweep``.
"""
