"""The quadruped expert's studies ([Raibert86]; the expert is :mod:`legged_envs.baselines.quadruped`):

* :mod:`~legged_envs.train.studies.quadruped.evaluate`: long runs at a fixed command with the gait's
  whole-stride metrics (the library the other studies and the tests run on);
* :mod:`~legged_envs.train.studies.quadruped.heading`: heading hold, turning and sideways steps of the trot;
* :mod:`~legged_envs.train.studies.quadruped.gaits`: the pace's or the bound's command grid, beside the trot,
  the paper's controller and the additions switched off;
* :mod:`~legged_envs.train.studies.quadruped.bound_check`: why the bound falls;
* :mod:`~legged_envs.train.studies.quadruped.cost_of_transport`: cost of transport against speed per gait;
* :mod:`~legged_envs.train.studies.quadruped.gait_choice`: ``QuadRun-v0`` on a speed ramp against each gait;
* :mod:`~legged_envs.train.studies.quadruped.gait_margins`: the margins of its gait and speed changes.
"""
