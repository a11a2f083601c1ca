"""RABBIT, the five-link planar biped running ([Morris06]): the expert of ``RabbitRun-v0``.

One module per role, as MuJoCo Playground gives each robot a folder:

* :mod:`~legged_envs.baselines.rabbit.bezier`: Bézier polynomials of the virtual constraints (eqs. 10-12);
* :mod:`~legged_envs.baselines.rabbit.gaits`: the designed gaits
  (:class:`~legged_envs.baselines.rabbit.gaits.Gait`) and their file;
* :mod:`~legged_envs.baselines.rabbit.dynamics`: coordinates and the controller's model copy (M, bias,
  Jacobians, impact);
* :mod:`~legged_envs.baselines.rabbit.hzd`: the HZD running controller (Sec. 3), ``RabbitHZDController``;
* :mod:`~legged_envs.baselines.rabbit.evaluate`: closed-loop runs and the Sec. 4.4 table
  (``python -m legged_envs.baselines.rabbit.evaluate``);
* :mod:`~legged_envs.baselines.rabbit.gait_design`: gait design by constrained optimization (Sec. 4)
  (``python -m legged_envs.baselines.rabbit.gait_design``);
* :mod:`~legged_envs.baselines.rabbit.poincare`: the Poincaré return map of the closed loop (Sec. 3.8)
  (``python -m legged_envs.baselines.rabbit.poincare``).
"""
