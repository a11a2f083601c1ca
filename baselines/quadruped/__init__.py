"""The quadruped of [Raibert86]: the virtual-leg controller (``virtual_leg``; its parameters
``params``, memory ``memory``, body ``body`` and control parts ``table_one``, ``support_servo``,
``foot_placement``, ``leg_lengths``), the gait-changing expert (``gait_choice``), its long runs
(``evaluate``) and the heading and turning report (``heading``)."""

from baselines.quadruped.evaluate import evaluate_expert
from baselines.quadruped.virtual_leg import PAPER_OFF, QuadrupedController

__all__ = ["PAPER_OFF", "QuadrupedController", "evaluate_expert"]
