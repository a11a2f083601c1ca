"""RABBIT, the five-link planar biped running ([Morris06]): the experts of ``RabbitRun-v0`` and
``RabbitWalkToRun-v0``.

One module per role, as MuJoCo Playground gives each robot a folder; the package holds the
controllers and what they load at run time only:

* :mod:`~legged_envs.baselines.rabbit.bezier`: Bézier polynomials of the virtual constraints (eqs. 10-12);
* :mod:`~legged_envs.baselines.rabbit.gaits`: the designed gaits
  (:class:`~legged_envs.baselines.rabbit.gaits.Gait`) and their files (``baselines/data/``);
* :mod:`~legged_envs.baselines.rabbit.dynamics`: coordinates and the controller's model copy (M, bias,
  Jacobians, impact);
* :mod:`~legged_envs.baselines.rabbit.hzd`: the HZD running controller (Sec. 3), ``RabbitHZDController``;
* :mod:`~legged_envs.baselines.rabbit.walking`: the HZD walking controller, ``RabbitHZDWalkingController``;
* :mod:`~legged_envs.baselines.rabbit.walk_run`: walking, the one-step transition and running (Sec. 5.2),
  ``RabbitWalkToRunController``.

The studies of these experts (closed-loop evaluation, the Poincaré maps, speed changes, the
reports) and the offline design of the gaits they load are :mod:`legged_envs.train.studies.rabbit`
(``python -m legged_envs.train.studies.rabbit.<name>``).
"""
