"""Generic 3-vector algebra for the recursive dynamics.

A 3-vector is a tuple ``(x, y, z)`` of *components*; a component is anything
that supports ``+ - *`` with floats: a Python float, a numpy array of the batch
shape, a :class:`repro.scalars.taylor.Jet` (numpy, CasADi or interval coefficients).
Components known to be exactly zero at build time are the Python float
``0.0``: the helpers below skip them, so a joint placement with an identity
rotation, or the zero velocity of the world, costs nothing.  Only ``+ - *``
are used on components, which is why the same code runs on every backend of
the Jet coefficient protocol (CONTRIBUTING.md).

A rotation is stored as the tuple of its three *columns* (each a 3-vector),
so that ``R @ v = v_x c_0 + v_y c_1 + v_z c_2``.  No units here: the callers
state them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

Comp = Any
Vec = tuple[Comp, Comp, Comp]

ZERO3: Vec = (0.0, 0.0, 0.0)


def is_zero(x: Comp) -> bool:
    """True when ``x`` is the build-time exact zero (a Python number equal to 0)."""
    return isinstance(x, (int, float)) and x == 0


def add(a: Comp, b: Comp) -> Comp:
    """``a + b``, skipping exact zeros."""
    if is_zero(a):
        return b
    if is_zero(b):
        return a
    return a + b


def sub(a: Comp, b: Comp) -> Comp:
    """``a - b``, skipping exact zeros."""
    if is_zero(b):
        return a
    if is_zero(a):
        return -b
    return a - b


def mul(a: Comp, b: Comp) -> Comp:
    """``a * b``; exact zero if either factor is one."""
    if is_zero(a) or is_zero(b):
        return 0.0
    return a * b


def scale(c: float, x: Comp) -> Comp:
    """``c * x`` for a constant float ``c`` (0 and ±1 handled without arithmetic)."""
    if c == 0.0 or is_zero(x):
        return 0.0
    if c == 1.0:
        return x
    if c == -1.0:
        return -x
    return x * c


def vadd(a: Vec, b: Vec) -> Vec:
    """Vector sum."""
    return (add(a[0], b[0]), add(a[1], b[1]), add(a[2], b[2]))


def vsub(a: Vec, b: Vec) -> Vec:
    """Vector difference."""
    return (sub(a[0], b[0]), sub(a[1], b[1]), sub(a[2], b[2]))


def vneg(a: Vec) -> Vec:
    """Negated vector."""
    return (scale(-1.0, a[0]), scale(-1.0, a[1]), scale(-1.0, a[2]))


def vscale(c: Comp, a: Vec) -> Vec:
    """Component ``c`` times vector ``a`` (``c`` may be a jet)."""
    return (mul(c, a[0]), mul(c, a[1]), mul(c, a[2]))


def cross(a: Vec, b: Vec) -> Vec:
    """Cross product ``a × b`` of two generic vectors."""
    return (
        sub(mul(a[1], b[2]), mul(a[2], b[1])),
        sub(mul(a[2], b[0]), mul(a[0], b[2])),
        sub(mul(a[0], b[1]), mul(a[1], b[0])),
    )


def dot(a: Vec, b: Vec) -> Comp:
    """Dot product of two generic vectors."""
    return add(add(mul(a[0], b[0]), mul(a[1], b[1])), mul(a[2], b[2]))


def ccross(c: np.ndarray, b: Vec) -> Vec:
    """Cross product ``c × b`` with a constant 3-vector ``c`` (linear in ``b``)."""
    return (
        sub(scale(c[1], b[2]), scale(c[2], b[1])),
        sub(scale(c[2], b[0]), scale(c[0], b[2])),
        sub(scale(c[0], b[1]), scale(c[1], b[0])),
    )


def cmatvec(m: np.ndarray, b: Vec) -> Vec:
    """Constant 3x3 matrix ``m`` times generic vector ``b`` (zeros skipped)."""
    return tuple(
        add(add(scale(m[i, 0], b[0]), scale(m[i, 1], b[1])), scale(m[i, 2], b[2]))
        for i in range(3)
    )  # type: ignore[return-value]


def cmatTvec(m: np.ndarray, b: Vec) -> Vec:
    """Transpose of a constant 3x3 matrix ``m`` times generic vector ``b``."""
    return cmatvec(m.T, b)


def const(v: np.ndarray) -> Vec:
    """A constant 3-vector as components (exact zeros kept as 0.0)."""
    return (float(v[0]), float(v[1]), float(v[2]))


# ----------------------------------------------------------------------------
# rotations about a joint axis, from the components c = cos(q), s = sin(q)
# ----------------------------------------------------------------------------


def rot_axis(kind: str, c: Comp, s: Comp, v: Vec, axis: np.ndarray | None = None) -> Vec:
    """``R(q) v`` for a rotation about the x, y, z or a unit ``axis``.

    Args:
        kind: ``"x"``, ``"y"``, ``"z"`` or ``"u"`` (unaligned, ``axis`` given).
        c: cos(q).
        s: sin(q).
        v: vector to rotate.
        axis: unit axis for ``kind == "u"``.
    """
    x, y, z = v
    if kind == "z":
        return (sub(mul(c, x), mul(s, y)), add(mul(s, x), mul(c, y)), z)
    if kind == "x":
        return (x, sub(mul(c, y), mul(s, z)), add(mul(s, y), mul(c, z)))
    if kind == "y":
        return (add(mul(c, x), mul(s, z)), y, sub(mul(c, z), mul(s, x)))
    # Rodrigues: R v = c v + s (k x v) + (1 - c)(k . v) k
    kv = ccross(axis, v)
    kd = add(add(scale(axis[0], x), scale(axis[1], y)), scale(axis[2], z))
    omc_kd = sub(kd, mul(c, kd))
    return tuple(
        add(add(mul(c, v[i]), mul(s, kv[i])), scale(axis[i], omc_kd)) for i in range(3)
    )  # type: ignore[return-value]


def rotT_axis(kind: str, c: Comp, s: Comp, v: Vec, axis: np.ndarray | None = None) -> Vec:
    """``R(q)^T v`` (the inverse rotation) for the same axes as :func:`rot_axis`."""
    x, y, z = v
    if kind == "z":
        return (add(mul(c, x), mul(s, y)), sub(mul(c, y), mul(s, x)), z)
    if kind == "x":
        return (x, add(mul(c, y), mul(s, z)), sub(mul(c, z), mul(s, y)))
    if kind == "y":
        return (sub(mul(c, x), mul(s, z)), y, add(mul(s, x), mul(c, z)))
    kv = ccross(axis, v)
    kd = add(add(scale(axis[0], x), scale(axis[1], y)), scale(axis[2], z))
    omc_kd = sub(kd, mul(c, kd))
    return tuple(
        add(sub(mul(c, v[i]), mul(s, kv[i])), scale(axis[i], omc_kd)) for i in range(3)
    )  # type: ignore[return-value]


def cross_axis(kind: str, a: Vec, w: Comp, axis: np.ndarray | None = None) -> Vec:
    """``a × (w e)`` with ``e`` the joint axis and ``w`` a component (a rate)."""
    x, y, z = a
    if kind == "z":  # a x e_z = (a_y, -a_x, 0)
        return (mul(y, w), scale(-1.0, mul(x, w)), 0.0)
    if kind == "x":  # a x e_x = (0, a_z, -a_y)
        return (0.0, mul(z, w), scale(-1.0, mul(y, w)))
    if kind == "y":  # a x e_y = (-a_z, 0, a_x)
        return (scale(-1.0, mul(z, w)), 0.0, mul(x, w))
    ae = (
        sub(scale(axis[2], y), scale(axis[1], z)),
        sub(scale(axis[0], z), scale(axis[2], x)),
        sub(scale(axis[1], x), scale(axis[0], y)),
    )
    return vscale(w, ae)


def axis_vec(kind: str, w: Comp, axis: np.ndarray | None = None) -> Vec:
    """The vector ``w e`` along the joint axis."""
    if kind == "x":
        return (w, 0.0, 0.0)
    if kind == "y":
        return (0.0, w, 0.0)
    if kind == "z":
        return (0.0, 0.0, w)
    return (scale(axis[0], w), scale(axis[1], w), scale(axis[2], w))


def axis_comp(kind: str, v: Vec, axis: np.ndarray | None = None) -> Comp:
    """``e · v``: the component of ``v`` along the joint axis."""
    if kind == "x":
        return v[0]
    if kind == "y":
        return v[1]
    if kind == "z":
        return v[2]
    return add(add(scale(axis[0], v[0]), scale(axis[1], v[1])), scale(axis[2], v[2]))


def quat_to_cols(qx: Comp, qy: Comp, qz: Comp, qw: Comp) -> tuple[Vec, Vec, Vec]:
    """Columns of the rotation of a unit quaternion (x, y, z, w) (Pinocchio's order)."""
    xx, yy, zz = mul(qx, qx), mul(qy, qy), mul(qz, qz)
    xy, xz, yz = mul(qx, qy), mul(qx, qz), mul(qy, qz)
    wx, wy, wz = mul(qw, qx), mul(qw, qy), mul(qw, qz)
    one_m = lambda a, b: sub(1.0, scale(2.0, add(a, b)))  # noqa: E731
    tw = lambda a, b: scale(2.0, add(a, b))  # noqa: E731
    tws = lambda a, b: scale(2.0, sub(a, b))  # noqa: E731
    r00, r01, r02 = one_m(yy, zz), tws(xy, wz), tw(xz, wy)
    r10, r11, r12 = tw(xy, wz), one_m(xx, zz), tws(yz, wx)
    r20, r21, r22 = tws(xz, wy), tw(yz, wx), one_m(xx, yy)
    return ((r00, r10, r20), (r01, r11, r21), (r02, r12, r22))


def cols_matvec(cols: tuple[Vec, Vec, Vec], v: Vec) -> Vec:
    """``R v`` for a rotation given by its columns."""
    return vadd(vadd(vscale(v[0], cols[0]), vscale(v[1], cols[1])), vscale(v[2], cols[2]))


def cols_matTvec(cols: tuple[Vec, Vec, Vec], v: Vec) -> Vec:
    """``R^T v`` for a rotation given by its columns."""
    return (dot(cols[0], v), dot(cols[1], v), dot(cols[2], v))


def cols_const_right(cols: tuple[Vec, Vec, Vec], m: np.ndarray) -> tuple[Vec, Vec, Vec]:
    """``R @ m`` for a constant 3x3 ``m`` (columns of the product)."""
    return tuple(
        vadd(vadd(tuple(scale(m[0, j], x) for x in cols[0]),
                  tuple(scale(m[1, j], x) for x in cols[1])),
             tuple(scale(m[2, j], x) for x in cols[2]))
        for j in range(3)
    )  # type: ignore[return-value]


def cols_rot_right(kind: str, cols: tuple[Vec, Vec, Vec], c: Comp, s: Comp,
                   axis: np.ndarray | None = None) -> tuple[Vec, Vec, Vec]:
    """``R @ R_axis(q)`` (columns of the product), ``c = cos q``, ``s = sin q``."""
    c0, c1, c2 = cols
    if kind == "z":
        return (vadd(vscale(c, c0), vscale(s, c1)), vsub(vscale(c, c1), vscale(s, c0)), c2)
    if kind == "x":
        return (c0, vadd(vscale(c, c1), vscale(s, c2)), vsub(vscale(c, c2), vscale(s, c1)))
    if kind == "y":
        return (vsub(vscale(c, c0), vscale(s, c2)), c1, vadd(vscale(s, c0), vscale(c, c2)))
    # general: column j of R Ra = R (Ra e_j)
    out = []
    for j in range(3):
        e = np.zeros(3)
        e[j] = 1.0
        raj = rot_axis("u", c, s, const(e), axis)
        out.append(cols_matvec(cols, raj))
    return tuple(out)  # type: ignore[return-value]


IDENTITY_COLS: tuple[Vec, Vec, Vec] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
