"""Build a :class:`~repro.models.RobotModel` from a URDF and a robot table (:mod:`.spec`).

What the model takes from where:

* kinematics, masses, inertias, joint position / velocity / torque limits: the URDF
  (Pinocchio's parser), with the composite base of :mod:`repro.models.base` as root
  joint (``spatial`` / ``planar``; ``fixed``: the root link welded to the world) and
  the free-flyer twin built from the same file; joints of ``locked`` are removed
  (``pin.buildReducedModel``, their bodies' masses stay on the parent); armature
  (rotor inertia) is not included, as in the paper's rigid-body model;
* each limit the table overrides: the table, with its cited source (the parameter
  table records which);
* the reference configuration: the SRDF's ``reference`` (``pin.loadReferenceConfigurations``,
  the base converted to the composite coordinates), or the table's joint angles
  with the base placed so that the lowest foot point is on z = 0;
* contact frames: the table (a frame of the URDF, or a new frame ``<name>_contact``
  at an offset of it);
* collision spheres: the table's list (and capsules), or enclosing spheres of the
  URDF's collision geometry (:mod:`repro.models.spheres`); pairs: the table's
  patterns, or the ``auto`` rule of :func:`auto_pairs`.

Errors name the field of the table and list what exists (frames, joints, SRDF
configurations).
"""

from __future__ import annotations

import fnmatch
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import pinocchio as pin

from repro.errors import ScenarioError
from repro.models import base as _base
from repro.models import spheres as _spheres
from repro.models.robot import ContactFrame, RobotModel
from repro.models.spec import RobotSpec


def _listing(names, limit: int = 400) -> str:
    s = ", ".join(names)
    return s if len(s) <= limit else s[:limit] + ", ..."


def check_urdf(spec: RobotSpec, where: str = "robot") -> None:
    """The URDF parses as XML with a ``<robot>`` root and at least one link."""
    try:
        root = ET.parse(spec.urdf).getroot()
    except ET.ParseError as exc:
        raise ScenarioError(f"{where}.urdf: {spec.urdf.name} is not valid XML: {exc}") from None
    if root.tag != "robot":
        raise ScenarioError(f"{where}.urdf: {spec.urdf.name} is not a URDF (root element "
                            f"<{root.tag}>, expected <robot>)")
    if root.find("link") is None:
        raise ScenarioError(f"{where}.urdf: {spec.urdf.name} declares no <link>")


def _load(spec: RobotSpec, root: str, where: str) -> pin.Model:
    rj = _base.root_joint(root)
    try:
        m = (pin.buildModelFromUrdf(str(spec.urdf)) if rj is None
             else pin.buildModelFromUrdf(str(spec.urdf), rj))
    except Exception as exc:  # Pinocchio raises ValueError / RuntimeError / std exceptions
        raise ScenarioError(f"{where}.urdf: Pinocchio cannot build {spec.urdf.name}: "
                            f"{exc}") from None
    names = list(m.names)
    for j in spec.locked:
        if j not in names:
            raise ScenarioError(f"{where}.locked.{j}: unknown joint; available: "
                                f"{_listing(names[1:])}")
    if spec.locked:
        q = pin.neutral(m)
        ids = []
        for j, v in spec.locked.items():
            jid = m.getJointId(j)
            jm = m.joints[jid]
            if jm.nq != 1:
                raise ScenarioError(f"{where}.locked.{j}: only 1-coordinate joints can be "
                                    f"locked at a value")
            q[jm.idx_q] = v
            ids.append(jid)
        m = pin.buildReducedModel(m, ids, q)
    m.name = spec.name
    return m


def _first_actuated(m: pin.Model, base: str) -> int:
    return 1 if base == "fixed" else 2


def _check_joints(m: pin.Model, base: str, where: str) -> list[str]:
    """Actuated joint names; every one a 1-coordinate joint with nq == nv."""
    names = list(m.names)[_first_actuated(m, base):]
    bad = [n for n in names if m.joints[m.getJointId(n)].nq != 1
           or m.joints[m.getJointId(n)].nv != 1]
    if bad:
        raise ScenarioError(f"{where}.urdf: joints {bad} are not 1-DOF joints with q̇ = v "
                            f"(continuous, floating, planar or spherical joints); make them "
                            f"revolute with limits or lock them ({where}.locked)")
    return names


def _contact_frames(spec: RobotSpec, models: list[pin.Model], where: str) -> None:
    """Add the frames of contacts that have an offset or a rotation (to every model)."""
    for c in spec.contacts.values():
        for m in models:
            if not m.existFrame(c.frame):
                raise ScenarioError(f"{where}.contacts.{c.name}.frame: no frame {c.frame!r} in "
                                    f"{spec.urdf.name}; available: "
                                    f"{_listing(f.name for f in m.frames)}")
            if not c.new_frame:
                continue
            f = m.frames[m.getFrameId(c.frame)]
            M = f.placement * pin.SE3(pin.rpy.rpyToMatrix(*c.rpy), np.array(c.offset))
            fname = f"{c.name}_contact"
            if m.existFrame(fname):
                raise ScenarioError(f"{where}.contacts.{c.name}: the URDF already has a frame "
                                    f"{fname!r}; rename the contact")
            m.addFrame(pin.Frame(fname, f.parentJoint, f.parentFrame, M, pin.FrameType.OP_FRAME))


def _composite_q(spec: RobotSpec, q_ff: np.ndarray) -> np.ndarray:
    """A free-flyer configuration -> the composite layout of ``spec.base``."""
    if spec.base == "fixed":
        return q_ff.copy()
    R = pin.Quaternion(q_ff[3:7]).normalized().toRotationMatrix()
    yaw, roll, pitch = _base.angles_from_rotation(R)
    if spec.base == "spatial":
        return np.concatenate([q_ff[:3], [yaw, roll, pitch], q_ff[7:]])
    return np.concatenate([[q_ff[0], q_ff[2], pitch], q_ff[7:]])


def _references(spec: RobotSpec, model: pin.Model, ff: pin.Model, names: list[str],
                contacts: dict[str, ContactFrame], where: str) -> tuple[np.ndarray, dict]:
    refs: dict[str, np.ndarray] = {}
    if spec.srdf is not None:
        src = ff if spec.base != "fixed" else model
        try:
            pin.loadReferenceConfigurations(src, str(spec.srdf), False)
        except Exception as exc:
            raise ScenarioError(f"{where}.srdf: Pinocchio cannot read {spec.srdf.name}: "
                                f"{exc}") from None
        for entry in src.referenceConfigurations:
            refs[str(entry.key())] = _composite_q(spec, np.array(entry.data(), dtype=float))
    if spec.reference_joints is not None:
        q = np.zeros(model.nq)
        nb = _base.BASE_SIZE[spec.base]
        for j, v in spec.reference_joints.items():
            if j not in names:
                raise ScenarioError(f"{where}.reference.joints.{j}: unknown joint; available: "
                                    f"{_listing(names)}")
            q[nb + names.index(j)] = v
        if spec.base != "fixed":
            feet = [c for c in contacts.values() if c.role == "foot"]
            if feet:
                data = model.createData()
                pin.framesForwardKinematics(model, data, q)
                zmin = min(float((c.points @ data.oMf[c.frame_id].rotation.T
                                  + data.oMf[c.frame_id].translation)[:, 2].min()) for c in feet)
                q[2 if spec.base == "spatial" else 1] = -zmin  # the base height
        refs[spec.reference] = q
        return q, refs
    if spec.reference is not None:
        if spec.reference not in refs:
            raise ScenarioError(f"{where}.reference: no configuration {spec.reference!r} in "
                                f"{spec.srdf.name if spec.srdf else '(no SRDF)'}; available: "
                                f"{', '.join(refs) or '(none)'}")
        return refs[spec.reference], refs
    if refs:
        k = "half_sitting" if "half_sitting" in refs else sorted(refs)[0]
        return refs[k], refs
    q = np.zeros(model.nq)
    if spec.base != "fixed":
        q0 = pin.neutral(ff)
        q = _composite_q(spec, q0)
    refs["neutral"] = q
    return q, refs


def _collision_spheres(spec: RobotSpec, full: pin.Model, model: pin.Model, where: str
                       ) -> dict[str, list[tuple[np.ndarray, float]]]:
    out: dict[str, list[tuple[np.ndarray, float]]] = {}
    if spec.spheres == "urdf":
        dirs = [str(p) for p in spec.package_dirs] + [str(spec.urdf.parent)]
        erd = None
        try:
            from repro.models.spec import erd_dir

            erd = erd_dir()
        except ScenarioError:  # pragma: no cover
            pass
        if erd is not None:
            dirs.append(str(erd.parent.parent))
        try:
            geom = pin.buildGeomFromUrdf(full, str(spec.urdf), pin.GeometryType.COLLISION,
                                         package_dirs=dirs)
        except Exception as exc:
            raise ScenarioError(f"{where}.collision.spheres: the collision geometry of "
                                f"{spec.urdf.name} cannot be loaded ({exc}); set "
                                f"{where}.package_dirs or give the spheres as a list") from None
        for g in geom.geometryObjects:
            fr = full.frames[g.parentFrame]
            link = fr.name
            # geometry placement is relative to the parent joint; express it in the link frame
            M = fr.placement.actInv(g.placement)
            try:
                sph = _spheres.geometry_spheres(g.geometry, M, spec.max_spheres,
                                                mesh_path=getattr(g, "meshPath", None))
            except TypeError as exc:
                raise ScenarioError(f"{where}.collision.spheres: link {link}: {exc}") from None
            if not model.existFrame(link):
                continue  # a body removed with a locked joint keeps no frame of its own
            out.setdefault(link, []).extend((np.asarray(c, float), float(r)) for c, r in sph)
    else:
        for f, c, r in spec.spheres:
            if not model.existFrame(f):
                raise ScenarioError(f"{where}.collision.spheres: no frame {f!r}; available: "
                                    f"{_listing(fr.name for fr in model.frames)}")
            out.setdefault(f, []).append((np.array(c, float), float(r)))
    for f, a, b, r in spec.capsules:
        if not model.existFrame(f):
            raise ScenarioError(f"{where}.collision.capsules: no frame {f!r}; available: "
                                f"{_listing(fr.name for fr in model.frames)}")
        out.setdefault(f, []).extend(_spheres.capsule_spheres(a, b, r, spec.max_spheres))
    return out


def auto_pairs(model: pin.Model, spheres: dict[str, list[tuple[np.ndarray, float]]],
               q: np.ndarray, clearance: float = 0.0) -> list[tuple[str, str]]:
    """The ``auto`` rule for self-collision pairs.

    The ``auto`` pair rule: every two sphere-carrying frames whose parent joints are
    neither the same nor parent and child (adjacent bodies touch at their joint), and
    whose spheres are all apart by more than ``clearance`` [m] at the reference q (a
    pair in contact there is in contact by design).
    """
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    frames = sorted(spheres, key=lambda f: model.getFrameId(f))
    world = {f: [(data.oMf[model.getFrameId(f)].act(c), r) for c, r in spheres[f]]
             for f in frames}
    out = []
    for i, a in enumerate(frames):
        ja = model.frames[model.getFrameId(a)].parentJoint
        for b in frames[i + 1:]:
            jb = model.frames[model.getFrameId(b)].parentJoint
            if ja == jb or model.parents[ja] == jb or model.parents[jb] == ja:
                continue
            dmin = min(float(np.linalg.norm(ca - cb)) - ra - rb
                       for ca, ra in world[a] for cb, rb in world[b])
            if dmin > clearance:
                out.append((a, b))
    return out


def _pairs(spec: RobotSpec, model: pin.Model, spheres, q0, where: str) -> list[tuple[str, str]]:
    if spec.pairs == "auto":
        return auto_pairs(model, spheres, q0)
    out: list[tuple[str, str]] = []
    frames = list(spheres)
    for i, (pa, pb) in enumerate(spec.pairs):
        fa = fnmatch.filter(frames, pa)
        fb = fnmatch.filter(frames, pb)
        for p, fl in ((pa, fa), (pb, fb)):
            if not fl:
                raise ScenarioError(f"{where}.collision.pairs[{i}]: {p!r} matches no frame with "
                                    f"collision spheres; frames with spheres: "
                                    f"{_listing(frames)}")
        for a in fa:
            for b in fb:
                if a != b and (a, b) not in out and (b, a) not in out:
                    out.append((a, b))
    return out


def _inertia_matrix(v) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = v
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def _mirrored(m: pin.Model, src: str, dst: str, where: str) -> np.ndarray:
    """A body's rotational inertia mirrored from another body.

    The rotational inertia of joint ``src``'s body reflected through the world x-z plane
    at the neutral configuration (where the two bodies must be mirror images: their
    CoMs reflected within 1 mm), expressed in joint ``dst``'s body frame.
    """
    d = m.createData()
    pin.forwardKinematics(m, d, pin.neutral(m))
    js, jd = m.getJointId(src), m.getJointId(dst)
    S = np.diag([1.0, -1.0, 1.0])
    cs = d.oMi[js].act(m.inertias[js].lever)
    cd = d.oMi[jd].act(m.inertias[jd].lever)
    if np.linalg.norm(S @ cs - cd) > 1e-3:
        raise ScenarioError(f"{where}.inertias.{dst}.mirror: the bodies of {src} and {dst} are "
                            f"not mirror images at the neutral configuration (CoMs "
                            f"{np.round(cs, 4)}, {np.round(cd, 4)} m)")
    Rs, Rd = np.asarray(d.oMi[js].rotation), np.asarray(d.oMi[jd].rotation)
    Iw = S @ Rs @ np.asarray(m.inertias[js].inertia) @ Rs.T @ S
    return Rd.T @ Iw @ Rd


def _replace_inertias(spec: RobotSpec, models: list[pin.Model], names: list[str],
                      where: str) -> None:
    """Apply the table's inertias and check every massive body's.

    Apply ``robot.inertias``, then require every massive body's rotational inertia to
    be positive definite (the dynamics build on it).
    """
    m0 = models[0]
    new = {}
    for j, it in spec.inertias.items():
        if j not in names:
            raise ScenarioError(f"{where}.inertias.{j}: unknown joint; available: "
                                f"{_listing(names)}")
        if it.mirror is not None:
            if it.mirror not in names:
                raise ScenarioError(f"{where}.inertias.{j}.mirror: unknown joint; available: "
                                    f"{_listing(names)}")
            new[j] = _mirrored(m0, it.mirror, j, where)
        else:
            new[j] = _inertia_matrix(it.inertia)
    for m in models:
        for j, Ic in new.items():
            jid = m.getJointId(j)
            I = m.inertias[jid]
            m.inertias[jid] = pin.Inertia(I.mass, I.lever, Ic)
    bad = []
    for jid in range(1, m0.njoints):
        I = m0.inertias[jid]
        if I.mass > 0 and np.linalg.eigvalsh(np.asarray(I.inertia)).min() <= 0:
            bad.append(m0.names[jid])
    if bad:
        raise ScenarioError(f"{where}.inertias: the bodies of {_listing(bad)} have mass but a "
                            f"rotational inertia that is not positive definite in "
                            f"{spec.urdf.name}; give {where}.inertias.<joint> (mirror or "
                            f"inertia) with its source")


def build(spec: RobotSpec, where: str = "robot") -> RobotModel:
    """The :class:`RobotModel` of a robot table.

    Raises:
        ScenarioError: a bad URDF or SRDF, an unknown frame or joint (the message
            names the field and lists what exists), a joint without a usable limit.
    """
    check_urdf(spec, where)
    model = _load(spec, spec.base, where)
    ff = _load(spec, "freeflyer", where) if spec.base != "fixed" else model.copy()
    full = (pin.buildModelFromUrdf(str(spec.urdf)) if spec.base == "fixed"
            else pin.buildModelFromUrdf(str(spec.urdf), _base.root_joint(spec.base)))
    names = _check_joints(model, spec.base, where)
    _replace_inertias(spec, [model, ff], names, where)
    _contact_frames(spec, [model, ff], where)
    contacts = {}
    for c in spec.contacts.values():
        fname = f"{c.name}_contact" if c.new_frame else c.frame
        contacts[c.name] = ContactFrame(
            c.name, fname, model.getFrameId(fname), np.array(c.points, dtype=float),
            np.array(c.normal, dtype=float), c.source or f"robot table: frame {c.frame}",
            role=c.role)
    idx = [model.joints[model.getJointId(n)].idx_v for n in names]
    lower = np.array(model.lowerPositionLimit[idx], dtype=float)
    upper = np.array(model.upperPositionLimit[idx], dtype=float)
    vel = np.array(model.velocityLimit[idx], dtype=float)
    tau = np.array(model.effortLimit[idx], dtype=float)
    src_urdf = f"URDF {spec.urdf.name}"
    srcs = {n: {"lower": src_urdf, "upper": src_urdf, "velocity_limit": src_urdf,
                "torque_limit": src_urdf} for n in names}
    for j, lim in spec.limits.items():
        if j not in names:
            raise ScenarioError(f"{where}.limits.{j}: unknown joint; available: "
                                f"{_listing(names)}")
        i = names.index(j)
        for attr, arr, key in (("lower", lower, "lower"), ("upper", upper, "upper"),
                               ("velocity", vel, "velocity_limit"),
                               ("torque", tau, "torque_limit")):
            v = getattr(lim, attr)
            if v is not None:
                arr[i] = v
                srcs[j][key] = lim.source
    for label, arr in (("torque", tau), ("velocity", vel)):
        bad = [n for n, v in zip(names, arr, strict=True) if not (np.isfinite(v) and v > 0)]
        if bad:
            raise ScenarioError(f"{where}.limits: the URDF states no {label} limit for "
                                f"{_listing(bad)}; give {where}.limits.<joint>.{label} with "
                                f"its source")
    bad = [n for n, a, b in zip(names, lower, upper, strict=True)
           if not (np.isfinite(a) and np.isfinite(b) and a < b and abs(a) < 1e3 and abs(b) < 1e3)]
    if bad:
        raise ScenarioError(f"{where}.limits: no finite position limits for {_listing(bad)}; "
                            f"give {where}.limits.<joint>.lower/upper with their source")
    for m in (model, ff):  # the limits the model states are those the suite checks
        iv = [m.joints[m.getJointId(n)].idx_v for n in names]
        iq = [m.joints[m.getJointId(n)].idx_q for n in names]
        lo, up, vl, el = (m.lowerPositionLimit.copy(), m.upperPositionLimit.copy(),
                          m.velocityLimit.copy(), m.effortLimit.copy())
        lo[iq], up[iq], vl[iv], el[iv] = lower, upper, vel, tau
        m.lowerPositionLimit, m.upperPositionLimit = lo, up
        m.velocityLimit, m.effortLimit = vl, el
    q0, refs = _references(spec, model, ff, names, contacts, where)
    a0 = q0[_base.BASE_SIZE[spec.base]:]
    out = [n for n, v, a, b in zip(names, a0, lower, upper, strict=True) if not a <= v <= b]
    if out:
        raise ScenarioError(f"{where}.reference: the reference configuration is outside the "
                            f"position limits at {_listing(out)}")
    spheres = _collision_spheres(spec, full, model, where)
    pairs = _pairs(spec, model, spheres, q0, where) if spheres else []
    rows = []
    for i, n in enumerate(names):
        for q, val, unit, key in (("lower", lower[i], "rad", "lower"),
                                  ("upper", upper[i], "rad", "upper"),
                                  ("velocity_limit", vel[i], "rad/s", "velocity_limit"),
                                  ("torque_limit", tau[i], "N.m", "torque_limit")):
            rows.append(("joint", n, q, float(val), unit, srcs[n][key]))
    for jid in range(1, model.njoints):
        rows.append(("link", model.names[jid], "mass", float(model.inertias[jid].mass), "kg",
                     src_urdf))
    for j, it in spec.inertias.items():
        rows.append(("link", j, "rotational_inertia", float(np.trace(
            model.inertias[model.getJointId(j)].inertia)), "kg.m^2 (trace)", it.source))
    params = pd.DataFrame(rows, columns=["kind", "name", "quantity", "value", "unit", "source"])
    sources = {
        "urdf": str(spec.urdf),
        "kinematics, masses, inertias": src_urdf,
        "position, velocity, torque limits": src_urdf + (
            f" (overridden: {', '.join(spec.limits)})" if spec.limits else ""),
        "reference configuration": (f"{spec.srdf.name} {spec.reference or ''}".strip()
                                    if spec.srdf is not None and spec.reference_joints is None
                                    else spec.reference_source or "robot table"),
        "collision spheres": (spec.collision_source or
                              ("enclosing spheres of the URDF collision geometry "
                               "(repro.models.spheres)" if spec.spheres == "urdf"
                               else "robot table")),
        "collision pairs": ("auto rule (repro.models.urdf.auto_pairs)" if spec.pairs == "auto"
                            else "robot table patterns"),
        "armature": "not included (0)",
    }
    if spec.inertias:
        sources["replaced inertias"] = "; ".join(f"{j}: {it.source}"
                                                 for j, it in spec.inertias.items())
    if spec.locked:
        sources["locked joints"] = ", ".join(f"{j} = {v}" for j, v in spec.locked.items())
    if spec.mu is not None:
        sources["mu"] = spec.mu_source or "robot table"
    sources.update(spec.sources)
    return RobotModel(
        name=spec.name, model=model, freeflyer_model=ff, base=spec.base, q0=q0,
        lower=lower, upper=upper, velocity_limit=vel, torque_limit=tau, joint_names=names,
        contact_frames=contacts, collision_spheres=spheres, sources=sources, parameters=params,
        mu=spec.mu, collision_pairs=pairs, references=refs, posture_defaults=spec.postures,
        urdf=str(spec.urdf))
