"""Per-model constant data of the recursive dynamics, read once from a ``pinocchio.Model``.

Composite joints are expanded into a chain of *elementary* joints (one per
sub-joint, the intermediate ones massless), so that the recursions in
:mod:`repro.dynamics.rnea` and :mod:`repro.dynamics.kinematics` only know a
handful of elementary motions:

====== ============================================= ====== ======
kind   Pinocchio joint                                 nq     nv
====== ============================================= ====== ======
``R``  ``JointModelRX/RY/RZ``, ``RevoluteUnaligned``   1      1
``P``  ``JointModelPX/PY/PZ``, ``PrismaticUnaligned``  1      1
``T``  ``JointModelTranslation``                       3      3
``F``  ``JointModelFreeFlyer`` (quaternion x,y,z,w)    7      6
``S``  ``JointModelSpherical`` (quaternion x,y,z,w)    4      3
====== ============================================= ====== ======

A ``JointModelComposite`` of these is supported (nested composites too).
Anything else raises :class:`~repro.errors.InputError` naming the joint.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from repro.errors import InputError

SUPPORTED_JOINTS = (
    "JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
    "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned",
    "JointModelTranslation", "JointModelFreeFlyer", "JointModelSpherical",
    "JointModelComposite",
)

_AXES = {"X": np.array([1.0, 0.0, 0.0]), "Y": np.array([0.0, 1.0, 0.0]),
         "Z": np.array([0.0, 0.0, 1.0])}


@dataclass
class Elem:
    """One elementary joint of the expanded tree.

    Attributes:
        kind: ``"R"``, ``"P"``, ``"T"``, ``"F"`` or ``"S"`` (see module doc).
        axis_kind: ``"x"``, ``"y"``, ``"z"`` or ``"u"`` (unaligned) for R and P.
        axis: unit axis (3,) in the joint frame, for R and P.
        parent: index of the parent elementary joint, -1 for the world.
        R0: rotation (3, 3) of the constant placement in the parent frame.
        p0: translation (3,) of the constant placement in the parent frame [m].
        R0_identity: whether ``R0`` is the identity (skipped in the recursions).
        iq: first configuration index.
        iv: first velocity index.
        nv: number of velocity coordinates.
        mass: mass of the body carried [kg] (0 for intermediate sub-joints).
        lever: centre of mass in the joint frame [m].
        inertia: rotational inertia about the centre of mass, joint frame [kg·m²].
        joint: Pinocchio joint id this elementary joint belongs to.
        ancestors: elementary indices from the root to this one (inclusive).
    """

    kind: str
    axis_kind: str | None
    axis: np.ndarray | None
    parent: int
    R0: np.ndarray
    p0: np.ndarray
    R0_identity: bool
    iq: int
    iv: int
    nv: int
    mass: float = 0.0
    lever: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    joint: int = 0
    ancestors: tuple[int, ...] = ()


@dataclass
class Compiled:
    """Constant data of one model (built by :func:`compile_model`, cached).

    Attributes:
        model: the ``pinocchio.Model``.
        elems: the elementary joints in topological order.
        joint_elem: Pinocchio joint id -> index of the elementary joint carrying
            its frame (the last sub-joint of a composite); entry 0 is -1 (world).
        nq: configuration size.
        nv: velocity size.
        gravity: gravity vector (3,) [m/s²] (``model.gravity.linear``).
        n_base: number of leading velocity rows that are not actuated.
        total_mass: [kg].
    """

    model: pin.Model
    elems: list[Elem]
    joint_elem: list[int]
    nq: int
    nv: int
    gravity: np.ndarray
    n_base: int
    total_mass: float


def _elementary(jm, name: str) -> list[tuple[str, str | None, np.ndarray | None, int, int]]:
    """(kind, axis_kind, axis, nq, nv) of a non-composite joint model."""
    sn = jm.shortname()
    if sn in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        ax = sn[-1]
        return [("R", ax.lower(), _AXES[ax], 1, 1)]
    if sn in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        ax = sn[-1]
        return [("P", ax.lower(), _AXES[ax], 1, 1)]
    if sn in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        axis = np.asarray(jm.extract().axis, dtype=float).copy()
        kind = "R" if sn.startswith("JointModelR") else "P"
        # an unaligned axis equal to a principal one uses the cheaper aligned formulas
        for k, e in _AXES.items():
            if np.array_equal(axis, e):
                return [(kind, k.lower(), e, 1, 1)]
        return [(kind, "u", axis, 1, 1)]
    if sn == "JointModelTranslation":
        return [("T", None, None, 3, 3)]
    if sn == "JointModelFreeFlyer":
        return [("F", None, None, 7, 6)]
    if sn == "JointModelSpherical":
        return [("S", None, None, 4, 3)]
    raise InputError(
        f"model: joint {name!r} has unsupported type {sn}; supported: {', '.join(SUPPORTED_JOINTS)}"
    )


def _expand(jm, placement: pin.SE3, name: str) -> list[tuple]:
    """Flatten a (possibly composite) joint into (placement, kind, axis_kind, axis, nq, nv)."""
    if jm.shortname() != "JointModelComposite":
        (kind, ak, ax, nq, nv), = _elementary(jm, name)
        return [(placement, kind, ak, ax, nq, nv)]
    comp = jm.extract()
    out: list[tuple] = []
    for k, (sub, sp) in enumerate(zip(comp.joints, comp.jointPlacements, strict=True)):
        pl = placement * sp if k == 0 else sp
        out.extend(_expand(sub, pl, name))
    return out


_FLOATING = ("JointModelFreeFlyer", "JointModelComposite", "JointModelTranslation",
             "JointModelPlanar")


def compile_model(model: pin.Model, n_base: int | None = None) -> Compiled:
    """Read the constant data of ``model`` (placements, axes, inertias, gravity).

    Args:
        model: a ``pinocchio.Model``.
        n_base: number of non-actuated leading velocity rows; default: the nv of
            joint 1 when it is a floating joint (free-flyer, composite,
            translation), else 0 (fixed base).

    Returns:
        The :class:`Compiled` structure.
    """
    if not isinstance(model, pin.Model):
        raise InputError(f"model: expected a pinocchio.Model or RobotModel, got {type(model)}")
    elems: list[Elem] = []
    joint_elem = [-1] * model.njoints
    for jid in range(1, model.njoints):
        jm = model.joints[jid]
        name = model.names[jid]
        parts = _expand(jm, model.jointPlacements[jid], name)
        parent = joint_elem[model.parents[jid]]
        iq, iv = jm.idx_q, jm.idx_v
        for k, (pl, kind, ak, ax, nq, nv) in enumerate(parts):
            R0 = np.array(pl.rotation, dtype=float)
            p0 = np.array(pl.translation, dtype=float)
            anc = (elems[parent].ancestors if parent >= 0 else ()) + (len(elems),)
            e = Elem(kind=kind, axis_kind=ak, axis=ax, parent=parent, R0=R0, p0=p0,
                     R0_identity=bool(np.array_equal(R0, np.eye(3))), iq=iq, iv=iv, nv=nv,
                     joint=jid, ancestors=anc)
            if k == len(parts) - 1:
                inert = model.inertias[jid]
                e.mass = float(inert.mass)
                e.lever = np.array(inert.lever, dtype=float)
                e.inertia = np.array(inert.inertia, dtype=float)
            elems.append(e)
            parent = len(elems) - 1
            iq += nq
            iv += nv
        if iq != jm.idx_q + jm.nq or iv != jm.idx_v + jm.nv:
            raise InputError(f"model: joint {name!r}: inconsistent sub-joint sizes")
        joint_elem[jid] = len(elems) - 1
    if n_base is None:
        n_base = 0
        if model.njoints > 1 and model.joints[1].shortname() in _FLOATING:
            n_base = model.joints[1].nv
    if not 0 <= n_base <= model.nv:
        raise InputError(f"n_base: must be in [0, {model.nv}], got {n_base}")
    return Compiled(model=model, elems=elems, joint_elem=joint_elem, nq=model.nq, nv=model.nv,
                    gravity=np.array(model.gravity.linear, dtype=float), n_base=int(n_base),
                    total_mass=float(sum(i.mass for i in model.inertias)))


_CACHE: dict[int, tuple[pin.Model, Compiled]] = {}


def compiled(model) -> Compiled:
    """The cached :class:`Compiled` of a ``pinocchio.Model`` or a ``RobotModel``.

    A ``RobotModel`` (anything with a ``.model`` attribute holding a
    ``pinocchio.Model``) may state its number of non-actuated rows in an
    attribute ``n_base``, ``nv_base`` or ``base_nv``.
    """
    if isinstance(model, Compiled):
        return model
    n_base = None
    pmodel = model
    if not isinstance(model, pin.Model):
        pmodel = getattr(model, "model", None)
        if not isinstance(pmodel, pin.Model):
            raise InputError(
                f"model: expected a pinocchio.Model or RobotModel, got {type(model).__name__}")
        for attr in ("n_base", "nv_base", "base_nv"):
            if isinstance(getattr(model, attr, None), int):
                n_base = getattr(model, attr)
                break
    key = (id(pmodel), n_base)
    hit = _CACHE.get(key)  # type: ignore[arg-type]
    if hit is not None and hit[0] is pmodel:
        return hit[1]
    c = compile_model(pmodel, n_base)
    _CACHE[key] = (pmodel, c)  # type: ignore[index]
    return c


def _pin_joint(e: Elem):
    if e.kind == "R":
        cls = {"x": pin.JointModelRX, "y": pin.JointModelRY, "z": pin.JointModelRZ}.get(
            e.axis_kind)
        return cls() if cls else pin.JointModelRevoluteUnaligned(e.axis)
    if e.kind == "P":
        cls = {"x": pin.JointModelPX, "y": pin.JointModelPY, "z": pin.JointModelPZ}.get(
            e.axis_kind)
        return cls() if cls else pin.JointModelPrismaticUnaligned(e.axis)
    if e.kind == "T":
        return pin.JointModelTranslation()
    if e.kind == "F":
        return pin.JointModelFreeFlyer()
    return pin.JointModelSpherical()


_EXPANDED: dict[int, tuple[pin.Model, pin.Model]] = {}


def expanded_model(model) -> pin.Model:
    """The same multibody with every composite joint split into elementary joints.

    Massless intermediate bodies carry the sub-joints; q and v are ordered as in
    the original model, and ``pin.rnea`` gives the same torques.  Why: in
    Pinocchio 4.1 the derivative algorithms (``computeRNEADerivatives``,
    ``computeCentroidalDynamicsDerivatives``) return wrong ∂/∂q and ∂/∂v for
    models with a ``JointModelComposite`` (measured against finite
    differences: errors of the size of the derivatives themselves), while
    they are right for the equivalent chain of elementary joints.  Frames are
    not copied.  Cached per model.
    """
    c = compiled(model)
    hit = _EXPANDED.get(id(c.model))
    if hit is not None and hit[0] is c.model:
        return hit[1]
    m = pin.Model()
    m.gravity = c.model.gravity
    ids: list[int] = []
    for k, e in enumerate(c.elems):
        pid = 0 if e.parent < 0 else ids[e.parent]
        jid = m.addJoint(pid, _pin_joint(e), pin.SE3(e.R0, e.p0),
                         f"{c.model.names[e.joint]}__{k}")
        m.appendBodyToJoint(jid, pin.Inertia(e.mass, e.lever, e.inertia), pin.SE3.Identity())
        ids.append(jid)
    if m.nq != c.nq or m.nv != c.nv:
        raise InputError("model: expansion changed the configuration size")
    _EXPANDED[id(c.model)] = (c.model, m)
    return m
