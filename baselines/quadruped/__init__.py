"""The quadruped of [Raibert86]: the virtual-leg controller (``virtual_leg``; its parameters
``params``, memory ``memory``, body ``body`` and control parts ``table_one``, ``support_servo``,
``foot_placement``, ``leg_lengths``), its heading estimate (``heading_estimate``) and the
gait-changing expert (``gait_choice``). Its studies (long runs, heading, gaits, cost of
transport, the gait choice) are :mod:`legged_envs.train.studies.quadruped`."""

from legged_envs.baselines.quadruped.virtual_leg import PAPER_OFF, QuadrupedController

__all__ = ["PAPER_OFF", "QuadrupedController"]
