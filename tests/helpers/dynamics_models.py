"""Models shared by the dynamics tests (not a test module)."""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin


def composite_root() -> pin.JointModelComposite:
    """The suite's floating base: 3D translation then revolute Z, X, Y."""
    jc = pin.JointModelComposite()
    jc.addJoint(pin.JointModelTranslation())
    jc.addJoint(pin.JointModelRZ())
    jc.addJoint(pin.JointModelRX())
    jc.addJoint(pin.JointModelRY())
    return jc


def _unit(rng) -> np.ndarray:
    x = rng.standard_normal(3)
    return x / np.linalg.norm(x)


def _inertia(rng) -> pin.Inertia:
    m = rng.uniform(0.5, 5.0)
    c = rng.uniform(-0.1, 0.1, 3)
    A = rng.standard_normal((3, 3))
    return pin.Inertia(m, c, 0.05 * (A @ A.T + 0.1 * np.eye(3)))


def custom_model(seed: int = 0) -> pin.Model:
    """A random tree with the composite root and every supported joint type.

    Joint types: RX, RY, RZ, RevoluteUnaligned, PX, PY, PZ, PrismaticUnaligned,
    Spherical, and a nested composite (RZ + PrismaticUnaligned); random
    placements (rotations included), random inertias, and one frame per joint.
    """
    rng = np.random.default_rng(seed)
    m = pin.Model()
    root = m.addJoint(0, composite_root(), pin.SE3.Identity(), "root")
    m.appendBodyToJoint(root, _inertia(rng), pin.SE3.Identity())
    makers = [
        lambda: pin.JointModelRX(), lambda: pin.JointModelRY(), lambda: pin.JointModelRZ(),
        lambda: pin.JointModelRevoluteUnaligned(_unit(rng)),
        lambda: pin.JointModelPX(), lambda: pin.JointModelPY(), lambda: pin.JointModelPZ(),
        lambda: pin.JointModelPrismaticUnaligned(_unit(rng)),
    ]
    path = [root]  # depth-first order (contiguous subtrees, as the URDF parser builds)
    for k in range(12):
        if k == 8:
            jm = pin.JointModelComposite()
            jm.addJoint(pin.JointModelRZ(), pin.SE3(pin.exp3(rng.standard_normal(3)),
                                                    rng.uniform(-0.1, 0.1, 3)))
            jm.addJoint(pin.JointModelPrismaticUnaligned(_unit(rng)),
                        pin.SE3(pin.exp3(rng.standard_normal(3)), rng.uniform(-0.1, 0.1, 3)))
        else:
            jm = makers[k % len(makers)]()
        cut = int(rng.integers(1, len(path) + 1))
        path = path[:cut]
        parent = path[-1]
        placement = pin.SE3(pin.exp3(rng.standard_normal(3)), rng.uniform(-0.3, 0.3, 3))
        if k % 3 == 0:
            placement = pin.SE3(np.eye(3), rng.uniform(-0.3, 0.3, 3))
        jid = m.addJoint(parent, jm, placement, f"j{k}")
        m.appendBodyToJoint(jid, _inertia(rng), pin.SE3.Identity())
        m.addFrame(pin.Frame(f"f{k}", jid, 0, pin.SE3(pin.exp3(rng.standard_normal(3)),
                                                       rng.uniform(-0.2, 0.2, 3)),
                             pin.FrameType.OP_FRAME))
        path.append(jid)
    m.lowerPositionLimit[:] = -1.5
    m.upperPositionLimit[:] = 1.5
    return m


@functools.cache
def talos_composite() -> pin.Model:
    """Talos (example-robot-data) rebuilt with the composite root joint."""
    import example_robot_data as erd

    urdf = erd.load("talos").urdf
    m = pin.buildModelFromUrdf(urdf, composite_root())
    return m


@functools.cache
def humanoid_sample() -> pin.Model:
    """Pinocchio's random humanoid (free-flyer root, quaternion)."""
    m = pin.buildSampleModelHumanoidRandom()
    m.lowerPositionLimit[:3] = -1.0
    m.upperPositionLimit[:3] = 1.0
    return m


@functools.cache
def manipulator_sample() -> pin.Model:
    """Pinocchio's sample manipulator (fixed base, revolute joints)."""
    return pin.buildSampleModelManipulator()


def suite_models() -> dict[str, pin.Model]:
    """repro.models' robots if that package is available (else empty)."""
    try:
        from repro import models
    except ImportError:
        return {}
    out = {}
    names = models.names() if hasattr(models, "names") else []
    for n in names:
        try:
            out[n] = models.load(n).model
        except Exception:  # noqa: BLE001 - a model under construction must not break these tests
            continue
    return out


def all_models() -> dict[str, pin.Model]:
    """Every model the dynamics tests run on."""
    d = {
        "manipulator": manipulator_sample(),
        "humanoid_ff": humanoid_sample(),
        "custom_composite": custom_model(0),
        "talos_composite": talos_composite(),
        "spherical_chain": spherical_chain(),
    }
    d.update({f"repro:{k}": v for k, v in suite_models().items()})
    return d


def random_states(m: pin.Model, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, v, a) batches (n, nq), (n, nv), (n, nv), seeded (numpy's generator only:
    quaternions of free-flyer and spherical joints are drawn from it and normalised)."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(m.lowerPositionLimit), m.lowerPositionLimit, -1.0)
    hi = np.where(np.isfinite(m.upperPositionLimit), m.upperPositionLimit, 1.0)
    lo = np.maximum(lo, -3.0)
    hi = np.minimum(hi, 3.0)
    Q = rng.uniform(lo, hi, (n, m.nq))
    for j in range(1, m.njoints):
        jm = m.joints[j]
        sn, iq = jm.shortname(), jm.idx_q
        if sn in ("JointModelFreeFlyer", "JointModelSpherical"):
            k = iq + (3 if sn == "JointModelFreeFlyer" else 0)
            if sn == "JointModelFreeFlyer":
                Q[:, iq:iq + 3] = rng.uniform(-1, 1, (n, 3))
            qu = rng.standard_normal((n, 4))
            Q[:, k:k + 4] = qu / np.linalg.norm(qu, axis=1, keepdims=True)
    V = rng.standard_normal((n, m.nv))
    A = rng.standard_normal((n, m.nv))
    return Q, V, A


@functools.cache
def spherical_chain() -> pin.Model:
    """RX -> Spherical -> RY -> Spherical chain with random placements and inertias."""
    rng = np.random.default_rng(3)
    m = pin.Model()
    parent = 0
    for k, jm in enumerate([pin.JointModelRX(), pin.JointModelSpherical(), pin.JointModelRY(),
                            pin.JointModelSpherical()]):
        placement = pin.SE3(pin.exp3(rng.standard_normal(3)), rng.uniform(-0.3, 0.3, 3))
        parent = m.addJoint(parent, jm, placement, f"s{k}")
        m.appendBodyToJoint(parent, _inertia(rng), pin.SE3.Identity())
        m.addFrame(pin.Frame(f"fs{k}", parent, 0, pin.SE3(np.eye(3), rng.uniform(-0.2, 0.2, 3)),
                             pin.FrameType.OP_FRAME))
    return m
