"""Kinematic quantities of a configuration, computed once per q (Pinocchio).

SLSQP asks for the function values and the Jacobians separately; :class:`Kinematics`
caches frame placements, frame Jacobians (LOCAL_WORLD_ALIGNED), the CoM and its
Jacobian for the last q it was given.  With the composite base, ∂/∂q of these
quantities equals Pinocchio's ∂/∂v (see :mod:`repro.models.base`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from repro.models import RobotModel
from repro.scalars.linalg import skew

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Kinematics:
    """Kinematic quantities at one q, computed once (SLSQP asks fun and jac separately)."""

    def __init__(self, robot: RobotModel):
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.key = None

    def at(self, q: np.ndarray) -> Kinematics:
        """Update to configuration q (no-op when q is the last one)."""
        k = q.tobytes()
        if k != self.key:
            pin.computeJointJacobians(self.model, self.data, q)
            pin.updateFramePlacements(self.model, self.data)
            self.com = pin.centerOfMass(self.model, self.data, q, False).copy()
            self.Jcom = pin.jacobianCenterOfMass(self.model, self.data, q, False).copy()
            self._J = {}
            self.key = k
        return self

    def frame(self, name: str) -> tuple[pin.SE3, np.ndarray]:
        """World placement of frame ``name`` and its (6, nv) LOCAL_WORLD_ALIGNED Jacobian."""
        fid = self.robot.frame_id(name)
        if fid not in self._J:
            self._J[fid] = pin.getFrameJacobian(self.model, self.data, fid, _LWA)
        return self.data.oMf[fid], self._J[fid]

    def point(self, name: str, p_local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World position [m] of ``p_local`` (in frame ``name``) and its (3, nv) Jacobian."""
        M, J = self.frame(name)
        r = M.rotation @ p_local
        return M.translation + r, J[:3] - skew(r) @ J[3:]
