"""Foot slip at loaded contacts: how far a model's contacts are from gripping.

MuJoCo's contacts are soft constraints: under a tangential load a foot that should stick moves
a little (its friction cone is approximated, pyramidal by default, and the constraint has a
time constant). :func:`loaded_contact_slip` measures that creep where it matters, at the
contacts that carry load: the horizontal speed of the foot's *material point* at the contact
(the geom's linear velocity plus its angular velocity crossed with the lever from the geom's
centre to the contact point). A rolling foot has zero slip there; the foot centre itself moves
by ``radius x rolling rate`` and that is not slip.

The contact is recomputed on a scratch ``MjData`` at the stepped state (``mj_forward``), so a
rollout that samples it is not changed.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable
from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["LOAD_THRESHOLD", "PhysicsVariant", "loaded_contact_slip"]

#: normal force (N) above which a contact counts as loaded
LOAD_THRESHOLD = 50.0


def loaded_contact_slip(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    scratch: mujoco.MjData,
    feet: Collection[int],
    grounds: Collection[int],
    threshold: float = LOAD_THRESHOLD,
) -> list[float]:
    """Horizontal slip speeds (m/s) at the contacts between a geom of ``feet`` and one of
    ``grounds`` (geom ids) whose normal force exceeds ``threshold`` (N), in the state of
    ``data``; ``scratch`` is a spare ``MjData`` of ``model`` that this overwrites."""
    scratch.qpos[:] = data.qpos
    scratch.qvel[:] = data.qvel
    scratch.act[:] = data.act
    scratch.ctrl[:] = data.ctrl
    scratch.qacc_warmstart[:] = data.qacc_warmstart
    mujoco.mj_forward(model, scratch)
    force6, vel = np.zeros(6), np.zeros(6)
    speeds = []
    for i in range(scratch.ncon):
        c = scratch.contact[i]
        foot = c.geom1 if c.geom1 in feet else c.geom2 if c.geom2 in feet else None
        other = c.geom2 if foot == c.geom1 else c.geom1
        if foot is None or other not in grounds:
            continue
        mujoco.mj_contactForce(model, scratch, i, force6)
        if force6[0] <= threshold:
            continue
        mujoco.mj_objectVelocity(model, scratch, mujoco.mjtObj.mjOBJ_GEOM, foot, vel, 0)
        point = vel[3:] + np.cross(vel[:3], c.pos - scratch.geom_xpos[foot])
        speeds.append(float(np.hypot(point[0], point[1])))
    return speeds


@dataclass(frozen=True)
class PhysicsVariant:
    """Changes to a model file's ``<option>`` and foot contact, for the physics checks that choose
    them; ``None`` keeps the file's value."""

    name: str
    timestep: float | None = None
    cone: str | None = None  # "pyramidal" or "elliptic"
    impratio: float | None = None
    noslip_iterations: int | None = None
    #: the foot-ground contact's time constant (s), set on the geoms :meth:`apply` is given
    contact_timeconst: float | None = None

    def apply(self, model: mujoco.MjModel, contact_geoms: Iterable[str] = ()) -> None:
        """Set this variant's options on ``model`` (the timestep too: keep the control period with
        the environment's ``frame_skip``); the contact time constant on ``contact_geoms``."""
        if self.timestep is not None:
            model.opt.timestep = self.timestep
        if self.cone is not None:
            model.opt.cone = (
                mujoco.mjtCone.mjCONE_ELLIPTIC if self.cone == "elliptic" else mujoco.mjtCone.mjCONE_PYRAMIDAL
            )
        if self.impratio is not None:
            model.opt.impratio = self.impratio
        if self.noslip_iterations is not None:
            model.opt.noslip_iterations = self.noslip_iterations
        if self.contact_timeconst is not None:
            for name in contact_geoms:
                model.geom(name).solref[0] = self.contact_timeconst
