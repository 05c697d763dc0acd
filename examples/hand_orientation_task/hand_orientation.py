"""An example task plugin that lives outside bench: a palm's orientation held, written in Python.

Use it without touching bench (from the repository root)::

    PYTHONPATH=examples/hand_orientation_task python -m bench controller=hand_orientation \
        'hydra.searchpath=[file://examples/hand_orientation_task/conf]'

``conf/controller/hand_orientation.yaml`` adds a level to the default stack that holds both
palms' orientation: the right palm's is *declared* from a built-in kind (a `FrameTask` with
``position_cost: 0``: no code), the left palm's is this `PythonTask`, which writes the same rows
in Python — a template for rows no built-in kind describes.

The task contract (docs/plugins.md): `bind` resolves names and declares the source rows,
`reset` holds the initial value, `fill` writes the Jacobian rows J (n_source, nv) and errors e
(n_source,) at the controller's kinematic configuration — world frame, metres and radians, e =
current − target — and the controller stacks ``cost * J dq = -gain * cost * e`` (mink's
residual convention; dq is the configuration displacement over one control period).
"""

from __future__ import annotations

from collections.abc import Mapping

import mink
import mujoco
import numpy as np

from bench.controller.tasks import PythonTask


class HandOrientationTask(PythonTask):
    """A frame's orientation held at its initial value: 3 rows, the world rotation vector of
    R R*ᵀ (rad) and the frame's world angular Jacobian (rad per unit of dq).

    Args:
        name: the task's name in the stack (given by the controller).
        frame: a robot frame role (``l_hand``, ``r_hand``, ``root``, ... : `Robot.sites`).
        cost: weight of the three rows. gain: fraction of the error corrected per control period.
    """

    def __init__(self, name: str, frame: str, cost: float = 1.0, gain: float = 1.0) -> None:
        self.frame = frame
        super().__init__(name, np.full(3, float(cost)), gain)

    def bind(self, model: mujoco.MjModel, sites: Mapping[str, str]) -> None:
        self.site_id = self._bind_site(model, sites)
        self._declare(model, 3, np.arange(3))  # 3 source rows, all of them task rows
        self._target_inverse = np.array([1.0, 0.0, 0.0, 0.0])  # conjugate of the target quaternion
        self._quat = np.zeros(4)
        self._difference = np.zeros(4)

    def reset(self, configuration: mink.Configuration) -> None:
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, configuration.data.site_xmat[self.site_id])
        mujoco.mju_negQuat(self._target_inverse, quat)

    def fill(self, configuration: mink.Configuration, jac: np.ndarray, err: np.ndarray) -> None:
        model, data = configuration.model, configuration.data
        mujoco.mj_jacSite(model, data, None, jac, self.site_id)  # rotation Jacobian, world frame
        mujoco.mju_mat2Quat(self._quat, data.site_xmat[self.site_id])
        mujoco.mju_mulQuat(self._difference, self._quat, self._target_inverse)  # R R*ᵀ
        mujoco.mju_quat2Vel(err, self._difference, 1.0)  # its rotation vector, rad
