"""Floating bases with nq == nv, and their mapping to Pinocchio's free-flyer.

Floating bases a B-spline can parameterise directly (nq == nv), and the
mapping to Pinocchio's quaternion free-flyer used as a cross-check.

Two base joints, both ``pinocchio.JointModelComposite`` whose velocity is the
time derivative of its coordinates (so a B-spline of the coordinates gives the
velocity by differentiation, no quaternion normalisation, no integration):

* ``spatial`` (6 coordinates): ``q_base = (x, y, z, yaw ψ, roll φ, pitch θ)``,
  a 3D translation (``JointModelTranslation``) followed by revolute joints about
  z, then x, then y: the base orientation is ``R = Rz(ψ) Rx(φ) Ry(θ)`` and the
  base origin is at ``p = (x, y, z)`` in the world frame [m].  Velocity
  ``v_base = (ẋ, ẏ, ż, ψ̇, φ̇, θ̇)``: the base-origin velocity in the *world*
  frame [m/s] and the Euler-angle rates [rad/s].  The parameterisation is
  singular at roll φ = ±π/2 (the robot lying on its side), never at any pitch,
  which is the direction a humanoid leans.
* ``planar`` (3 coordinates): ``q_base = (x, z, pitch θ)``: prismatic along
  world x, prismatic along world z, revolute about y.  Velocity
  ``(ẋ, ż, θ̇)``: world-frame [m/s] and [rad/s].  No singularity.
* ``fixed`` (0 coordinates): the root body is welded to the world (an arm on a
  table); ``q`` holds the actuated joints only and the free-flyer twin is the
  model itself.

Generic code reads the composite through ``model.joints[1].extract()`` (a
``JointModelComposite`` whose ``.joints`` are the sub-joints above, in order,
and whose ``.jointPlacements`` are identities).

Pinocchio's free-flyer uses ``q = (p, quaternion xyzw)`` and a velocity
``v = (R^T ṗ, ω_body)``, the base spatial velocity in the *base* frame.
:func:`to_freeflyer` maps a composite state ``(q, v, a)`` to the free-flyer
state of the same motion; the joint torques and the base body's spatial force
agree between the two models (tested in ``tests/models/test_models.py``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from repro.errors import InputError

#: Base kinds and their number of coordinates.
BASE_SIZE = {"spatial": 6, "planar": 3, "fixed": 0, "freeflyer": 7}

#: Base kinds a :class:`repro.models.RobotModel` may have (nq == nv).
COMPOSITE_KINDS = ("spatial", "planar", "fixed")

#: Names of the base coordinates, in order.
BASE_COORDINATES = {
    "spatial": ("x", "y", "z", "yaw", "roll", "pitch"),
    "planar": ("x", "z", "pitch"),
    "fixed": (),
}


def composite_spatial() -> pin.JointModelComposite:
    """The 6-coordinate base: translation, then RZ (yaw), RX (roll), RY (pitch)."""
    j = pin.JointModelComposite(pin.JointModelTranslation())
    j.addJoint(pin.JointModelRZ())
    j.addJoint(pin.JointModelRX())
    j.addJoint(pin.JointModelRY())
    return j


def composite_planar() -> pin.JointModelComposite:
    """The 3-coordinate sagittal base: PX, PZ (world axes), then RY (pitch)."""
    j = pin.JointModelComposite(pin.JointModelPX())
    j.addJoint(pin.JointModelPZ())
    j.addJoint(pin.JointModelRY())
    return j


def root_joint(kind: str):
    """Root joint model of a base kind.

    Root joint model of a base ``kind`` ("spatial", "planar", "freeflyer"; "fixed":
    None, i.e. the URDF root link welded to the world).
    """
    if kind == "spatial":
        return composite_spatial()
    if kind == "planar":
        return composite_planar()
    if kind == "freeflyer":
        return pin.JointModelFreeFlyer()
    if kind == "fixed":
        return None
    raise InputError(f"kind: unknown base kind {kind!r}; use spatial, planar, fixed or "
                     f"freeflyer")


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def base_rotation(yaw: float, roll: float, pitch: float) -> np.ndarray:
    """``R = Rz(yaw) Rx(roll) Ry(pitch)`` [rad] -> (3, 3) rotation matrix."""
    return _rz(yaw) @ _rx(roll) @ _ry(pitch)


def angles_from_rotation(R: np.ndarray) -> tuple[float, float, float]:
    """Inverse of :func:`base_rotation`: (yaw, roll, pitch) [rad], roll in [-π/2, π/2].

    Raises:
        InputError: ``R`` is at the singularity (|roll| = π/2 within 1e-9).
    """
    R = np.asarray(R, dtype=float)
    # R[2,1] = sin(roll); R[2,0] = -cos(roll) sin(pitch); R[2,2] = cos(roll) cos(pitch)
    # R[0,1] = -sin(yaw) cos(roll); R[1,1] = cos(yaw) cos(roll)
    s = float(np.clip(R[2, 1], -1.0, 1.0))
    if abs(abs(s) - 1.0) < 1e-9:
        raise InputError("R: orientation at the roll = ±π/2 singularity of the base angles")
    roll = float(np.arcsin(s))
    pitch = float(np.arctan2(-R[2, 0], R[2, 2]))
    yaw = float(np.arctan2(-R[0, 1], R[1, 1]))
    return yaw, roll, pitch


def angular_rate_matrix(yaw: float, roll: float, pitch: float) -> np.ndarray:
    """E such that ω_body = E · (ψ̇, φ̇, θ̇) for ``R = Rz(ψ) Rx(φ) Ry(θ)``.

    ω_body = Ry(θ)ᵀ Rx(φ)ᵀ e_z ψ̇ + Ry(θ)ᵀ e_x φ̇ + e_y θ̇ [rad/s]; det E = cos φ.
    """
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    return np.array([
        [-sp * cr, cp, 0.0],
        [sr, 0.0, 1.0],
        [cp * cr, sp, 0.0],
    ])


def angular_rate_matrix_dot(angles, rates) -> np.ndarray:
    """Time derivative of :func:`angular_rate_matrix` along ``rates`` [rad/s]."""
    _, roll, pitch = angles
    _, droll, dpitch = rates
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    return np.array([
        [-cp * dpitch * cr + sp * sr * droll, -sp * dpitch, 0.0],
        [cr * droll, 0.0, 0.0],
        [-sp * dpitch * cr - cp * sr * droll, cp * dpitch, 0.0],
    ])


def to_freeflyer(kind: str, q, v=None, a=None):
    """Map a composite-base state to the free-flyer state of the same motion.

    Args:
        kind: "spatial" (q[:6] = x, y, z, yaw, roll, pitch), "planar"
            (q[:3] = x, z, pitch) or "fixed" (no base: the state is returned
            unchanged, as copies); the actuated coordinates follow.
        q: configuration [m, rad].
        v: velocity ``q̇`` [m/s, rad/s] (optional).
        a: acceleration ``q̈`` [m/s², rad/s²] (optional).

    Returns:
        ``(q_ff, v_ff, a_ff)`` for the free-flyer model (7 + n, 6 + n, 6 + n);
        ``v_ff``/``a_ff`` are None when ``v``/``a`` are None.  ``v_ff[:6]`` is
        the base spatial velocity in the base frame (linear, angular) and
        ``a_ff[:6]`` its time derivative, as Pinocchio's free-flyer uses them.
    """
    nb = BASE_SIZE.get(kind)
    if nb is None or kind == "freeflyer":
        raise InputError(f"kind: expected 'spatial', 'planar' or 'fixed', got {kind!r}")
    q = np.asarray(q, dtype=float)
    v_given, a_given = v is not None, a is not None
    v = np.zeros_like(q) if v is None else np.asarray(v, dtype=float)
    a = np.zeros_like(q) if a is None else np.asarray(a, dtype=float)
    if q.ndim != 1 or q.size < nb or q.shape != v.shape or q.shape != a.shape:
        raise InputError(f"q, v, a: expected equal 1-D shapes of size >= {nb}")
    if kind == "fixed":
        return q.copy(), (v.copy() if v_given else None), (a.copy() if a_given else None)
    if kind == "spatial":
        p, dp, ddp = q[:3], v[:3], a[:3]
        yaw, roll, pitch = q[3:6]
        rates, accs = v[3:6], a[3:6]
    else:  # planar: (x, z, pitch) in the world x-z plane
        p = np.array([q[0], 0.0, q[1]])
        dp = np.array([v[0], 0.0, v[1]])
        ddp = np.array([a[0], 0.0, a[1]])
        yaw, roll, pitch = 0.0, 0.0, q[2]
        rates = np.array([0.0, 0.0, v[2]])
        accs = np.array([0.0, 0.0, a[2]])
    R = base_rotation(yaw, roll, pitch)
    E = angular_rate_matrix(yaw, roll, pitch)
    omega = E @ rates
    lin = R.T @ dp
    domega = E @ accs + angular_rate_matrix_dot((yaw, roll, pitch), rates) @ rates
    # d/dt (Rᵀ ṗ) = -[ω]x Rᵀ ṗ + Rᵀ p̈
    dlin = -np.cross(omega, lin) + R.T @ ddp
    quat = pin.Quaternion(R).coeffs()  # x, y, z, w
    q_ff = np.concatenate([p, quat, q[nb:]])
    v_ff = np.concatenate([lin, omega, v[nb:]])
    a_ff = np.concatenate([dlin, domega, a[nb:]])
    return q_ff, (v_ff if v_given else None), (a_ff if a_given else None)
