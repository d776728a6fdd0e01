"""A robot described as data: the ``[robot]`` table of a scenario (or of a built-in).

Layout (every field optional unless marked *required*)::

    [robot]
    name = "my_robot"            # registry name (default: the URDF file stem)
    urdf = "my_robot.urdf"       # required; relative paths: from the file's directory;
                                 # "example-robot-data:<path>" = the installed package
    srdf = "my_robot.srdf"       # reference configurations
    reference = "half_sitting"   # the SRDF's configuration used as q0 ...
    # ... or a table: reference = { name = "standing", joints = { knee = 0.3 }, source = "..." }
    base = "spatial"             # spatial | planar | fixed (repro.models.base)
    mu = 0.8                     # the friction coefficient the robot states (with mu_source)
    locked = { finger_joint = 0.0 }   # joints locked at a value [rad] (removed)
    package_dirs = ["meshes"]    # where package:// meshes are found (for collision meshes)

    [robot.contacts.r_sole]      # one table per contact
    frame = "r_ankle_link"       # required: a frame of the URDF
    role = "foot"                # foot | hand | seat | other
    offset = [0.0, 0.0, -0.05]   # contact origin in `frame` [m] (a new frame <name>_contact)
    rpy = [0.0, 0.0, 0.0]        # its orientation in `frame` [rad]
    # geometry: a rectangle centred on the origin ...
    length = 0.22; width = 0.12  # [m] along x / y of the contact frame
    # ... or corners = [[x, y, z], ...] [m] in the contact frame; default: one point
    # at the origin (point = [x, y, z] is a shorthand for offset = ..., one point)
    normal = [0.0, 0.0, 1.0]     # contact normal in the contact frame
    source = "where these numbers come from"

    [robot.collision]
    spheres = "urdf"             # enclose the URDF's collision geometry (repro.models.spheres)
    # or: spheres = [{ frame = "torso", center = [0, 0, 0.1], radius = 0.15 }, ...]
    capsules = [{ frame = "l_forearm", a = [0, 0, 0], b = [0, 0, -0.2], radius = 0.04 }]
    pairs = [["*_forearm", "torso"]]   # frame-name patterns (fnmatch), or "auto", or []
    max_spheres = 4              # per collision geometry (spheres = "urdf")
    source = "..."

    [robot.limits.knee]          # override a URDF limit, with its source (required)
    torque = 120.0; velocity = 10.0; lower = 0.0; upper = 2.4; source = "datasheet ..."

    [robot.inertias.r_knee]      # replace the rotational inertia of a joint's body (about
    mirror = "l_knee"            # its CoM): another body's mirrored in y (Ixy, Iyz negated),
    # or inertia = [ixx, iyy, izz, ixy, ixz, iyz] [kg m^2]; source required
    source = "the URDF gives 0 for r_knee; mirrored from l_knee"

    [robot.postures]             # the named postures' stated choices (PostureDefaults)
    table = [0.60, 0.45]         # height, distance [m]
    wall = [0.45, 1.0]           # distance, height [m]
    hand_spacing = ["r_shoulder_joint", "l_shoulder_joint"]
    reach_reference = { r_elbow = -1.2 }
    sitting_reference = { hip = -1.45 }
    source = "..."

:func:`parse` validates the table into a :class:`RobotSpec` (paths resolved) and
raises :class:`repro.errors.ScenarioError` naming the field (``robot.contacts.r_sole.
frame``); what depends on the URDF (frame and joint names) is checked by
:func:`repro.models.urdf.build`, whose errors name the field and list what exists.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from repro.errors import ScenarioError
from repro.models.robot import ROLES, PostureDefaults

BASES = ("spatial", "planar", "fixed")
FIELDS = ("name", "urdf", "srdf", "reference", "base", "mu", "mu_source", "locked",
          "package_dirs", "contacts", "collision", "limits", "inertias", "postures",
          "description",
          "sources")
CONTACT_FIELDS = ("frame", "role", "offset", "rpy", "point", "corners", "length", "width",
                  "normal", "source")
COLLISION_FIELDS = ("spheres", "capsules", "pairs", "max_spheres", "source")
LIMIT_FIELDS = ("lower", "upper", "velocity", "torque", "source")
INERTIA_FIELDS = ("mirror", "inertia", "source")
POSTURE_FIELDS = ("table", "wall", "hand_spacing", "reach_reference", "sitting_reference",
                  "source")
#: Prefix of paths inside the installed example-robot-data package.
ERD = "example-robot-data:"


@dataclass(frozen=True)
class ContactSpec:
    """A contact of the robot table (coordinates in the contact frame [m])."""

    name: str
    frame: str
    role: str
    offset: tuple[float, float, float]
    rpy: tuple[float, float, float]
    points: tuple[tuple[float, float, float], ...]
    normal: tuple[float, float, float]
    source: str

    @property
    def new_frame(self) -> bool:
        """Whether the contact needs its own frame (an offset or a rotation)."""
        return any(self.offset) or any(self.rpy)


@dataclass(frozen=True)
class LimitSpec:
    """Overrides of one joint's URDF limits (None: keep the URDF's), with their source."""

    joint: str
    lower: float | None
    upper: float | None
    velocity: float | None
    torque: float | None
    source: str


@dataclass(frozen=True)
class InertiaSpec:
    """A replacement of one body's rotational inertia (about its CoM), with its source."""

    joint: str
    mirror: str | None
    inertia: tuple[float, ...] | None
    source: str


@dataclass
class RobotSpec:
    """A validated robot table (see the module docstring); paths are absolute."""

    name: str
    urdf: Path
    srdf: Path | None = None
    reference: str | None = None
    reference_joints: dict[str, float] | None = None
    reference_source: str = ""
    base: str = "spatial"
    mu: float | None = None
    mu_source: str = ""
    locked: dict[str, float] = field(default_factory=dict)
    package_dirs: list[Path] = field(default_factory=list)
    contacts: dict[str, ContactSpec] = field(default_factory=dict)
    spheres: str | list[tuple[str, tuple[float, float, float], float]] = "urdf"
    capsules: list[tuple[str, tuple, tuple, float]] = field(default_factory=list)
    pairs: str | list[tuple[str, str]] = "auto"
    max_spheres: int = 4
    collision_source: str = ""
    limits: dict[str, LimitSpec] = field(default_factory=dict)
    inertias: dict[str, InertiaSpec] = field(default_factory=dict)
    postures: PostureDefaults = field(default_factory=PostureDefaults)
    description: str = ""
    sources: dict[str, str] = field(default_factory=dict)
    raw: dict[str, Any] = field(default_factory=dict)

    def definition(self) -> str:
        """A digest of the definition.

        A digest of the definition: the table (paths resolved) and the bytes of the
        URDF and SRDF.  Two specs with equal digests build the same model.
        """
        h = hashlib.sha256(json.dumps(_plain(self.raw), sort_keys=True).encode())
        for p in (self.urdf, self.srdf):
            if p is not None and p.is_file():
                h.update(p.read_bytes())
        return h.hexdigest()


def _plain(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, Path):
        return str(v)
    return v


# ----------------------------------------------------------------------- helpers
def _num(v: Any, where: str, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(f"{where}: expected a number, got {v!r}")
    x = float(v)
    if not math.isfinite(x):
        raise ScenarioError(f"{where}: must be finite, got {v!r}")
    if positive and x <= 0:
        raise ScenarioError(f"{where}: must be > 0, got {v!r}")
    return x


def _vec(v: Any, where: str, n: int = 3) -> tuple[float, ...]:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise ScenarioError(f"{where}: expected a list of {n} numbers, got {v!r}")
    return tuple(_num(x, f"{where}[{i}]") for i, x in enumerate(v))


def _str(v: Any, where: str) -> str:
    if not isinstance(v, str) or not v:
        raise ScenarioError(f"{where}: expected a non-empty string, got {v!r}")
    return v


def _table(v: Any, where: str) -> dict:
    if not isinstance(v, dict):
        raise ScenarioError(f"{where}: expected a table, got {type(v).__name__}")
    return v


def _known(t: dict, fields: tuple[str, ...], where: str) -> None:
    bad = set(t) - set(fields)
    if bad:
        raise ScenarioError(f"{where}.{sorted(bad)[0]}: unknown field (known: "
                            f"{', '.join(fields)})")


def _joint_values(v: Any, where: str) -> dict[str, float]:
    t = _table(v, where)
    return {str(k): _num(x, f"{where}.{k}") for k, x in t.items()}


def erd_dir() -> Path:
    """``share/example-robot-data/robots`` of the installed example-robot-data package."""
    try:
        from example_robot_data.robots_loader import getModelPath
    except ImportError:  # pragma: no cover - the package is a core dependency
        raise ScenarioError("example-robot-data is not installed") from None
    return Path(getModelPath("talos_data/robots/talos_reduced.urdf")).resolve()


def resolve_path(v: Any, where: str, base_dir: Path | None) -> Path:
    """Resolve a file path of the robot table.

    A file path of the robot table: ``example-robot-data:<path>`` inside the installed
    package, relative paths from ``base_dir`` (the scenario file's directory).
    """
    s = _str(v, where)
    if s.startswith(ERD):
        p = erd_dir() / s[len(ERD):]
    else:
        p = Path(s).expanduser()
        if not p.is_absolute():
            p = (base_dir or Path.cwd()) / p
    p = p.resolve()
    if not p.exists():
        raise ScenarioError(f"{where}: file {str(p)!r} not found")
    if not p.is_file():
        raise ScenarioError(f"{where}: {str(p)!r} is not a file")
    return p


def _contact(name: str, c: Any, where: str) -> ContactSpec:
    c = _table(c, where)
    _known(c, CONTACT_FIELDS, where)
    frame = _str(c.get("frame"), f"{where}.frame")
    role = c.get("role", "other")
    if role not in ROLES:
        raise ScenarioError(f"{where}.role: must be one of {', '.join(ROLES)}; got {role!r}")
    offset = _vec(c.get("offset", [0.0, 0.0, 0.0]), f"{where}.offset")
    rpy = _vec(c.get("rpy", [0.0, 0.0, 0.0]), f"{where}.rpy")
    geo = [k for k in ("point", "corners", "length") if k in c]
    if "width" in c and "length" not in c:
        raise ScenarioError(f"{where}.width: a rectangle needs length and width")
    if len(geo) > 1:
        raise ScenarioError(f"{where}: give one geometry (point, corners, or length/width); "
                            f"got {', '.join(geo)}")
    if "point" in c:
        if "offset" in c:
            raise ScenarioError(f"{where}.point: a point is its own offset; give one of them")
        offset = _vec(c["point"], f"{where}.point")
        pts: tuple = ((0.0, 0.0, 0.0),)
    elif "corners" in c:
        cs = c["corners"]
        if not isinstance(cs, list) or len(cs) < 1:
            raise ScenarioError(f"{where}.corners: expected a list of [x, y, z] points")
        pts = tuple(_vec(p, f"{where}.corners[{i}]") for i, p in enumerate(cs))
    elif "length" in c:
        if "width" not in c:
            raise ScenarioError(f"{where}.length: a rectangle needs length and width")
        hx = _num(c["length"], f"{where}.length", positive=True) / 2
        hy = _num(c["width"], f"{where}.width", positive=True) / 2
        pts = ((hx, hy, 0.0), (hx, -hy, 0.0), (-hx, -hy, 0.0), (-hx, hy, 0.0))
    else:
        pts = ((0.0, 0.0, 0.0),)
    normal = _vec(c.get("normal", [0.0, 0.0, 1.0]), f"{where}.normal")
    nn = float(np.linalg.norm(normal))
    if nn == 0:
        raise ScenarioError(f"{where}.normal: must be non-zero")
    normal = tuple(float(x) / nn for x in normal)
    src = c.get("source", "")
    if not isinstance(src, str):
        raise ScenarioError(f"{where}.source: expected a string")
    return ContactSpec(name, frame, role, offset, rpy, pts, normal, src)  # type: ignore[arg-type]


def _collision(t: Any, where: str, spec: RobotSpec) -> None:
    t = _table(t, where)
    _known(t, COLLISION_FIELDS, where)
    sp = t.get("spheres", "urdf")
    if sp == "urdf":
        spec.spheres = "urdf"
    elif isinstance(sp, list):
        out = []
        for i, s in enumerate(sp):
            w = f"{where}.spheres[{i}]"
            s = _table(s, w)
            _known(s, ("frame", "center", "radius"), w)
            out.append((_str(s.get("frame"), f"{w}.frame"), _vec(s.get("center"), f"{w}.center"),
                        _num(s.get("radius"), f"{w}.radius", positive=True)))
        spec.spheres = out
    else:
        raise ScenarioError(f"{where}.spheres: expected \"urdf\" or a list of "
                            f"{{frame, center, radius}} tables, got {sp!r}")
    caps = t.get("capsules", [])
    if not isinstance(caps, list):
        raise ScenarioError(f"{where}.capsules: expected a list")
    for i, s in enumerate(caps):
        w = f"{where}.capsules[{i}]"
        s = _table(s, w)
        _known(s, ("frame", "a", "b", "radius"), w)
        spec.capsules.append((_str(s.get("frame"), f"{w}.frame"), _vec(s.get("a"), f"{w}.a"),
                              _vec(s.get("b"), f"{w}.b"),
                              _num(s.get("radius"), f"{w}.radius", positive=True)))
    pairs = t.get("pairs", "auto")
    if pairs == "auto":
        spec.pairs = "auto"
    elif isinstance(pairs, list):
        pl = []
        for i, p in enumerate(pairs):
            if not (isinstance(p, list) and len(p) == 2 and all(isinstance(x, str) for x in p)):
                raise ScenarioError(f"{where}.pairs[{i}]: expected [\"frame_a\", \"frame_b\"] "
                                    f"(fnmatch patterns), got {p!r}")
            pl.append((p[0], p[1]))
        spec.pairs = pl
    else:
        raise ScenarioError(f"{where}.pairs: expected \"auto\" or a list of frame pairs")
    ms = t.get("max_spheres", 4)
    if isinstance(ms, bool) or not isinstance(ms, int) or not 1 <= ms <= 16:
        raise ScenarioError(f"{where}.max_spheres: expected an integer in [1, 16], got {ms!r}")
    spec.max_spheres = ms
    spec.collision_source = str(t.get("source", ""))


def _limits(t: Any, where: str) -> dict[str, LimitSpec]:
    out = {}
    for j, lt in _table(t, where).items():
        w = f"{where}.{j}"
        lt = _table(lt, w)
        _known(lt, LIMIT_FIELDS, w)
        if "source" not in lt or not isinstance(lt["source"], str) or not lt["source"].strip():
            raise ScenarioError(f"{w}.source: an overridden limit needs the source of its value")
        vals = {}
        for k in ("lower", "upper"):
            vals[k] = None if k not in lt else _num(lt[k], f"{w}.{k}")
        for k in ("velocity", "torque"):
            vals[k] = None if k not in lt else _num(lt[k], f"{w}.{k}", positive=True)
        if all(v is None for v in vals.values()):
            raise ScenarioError(f"{w}: give at least one of lower, upper, velocity, torque")
        if vals["lower"] is not None and vals["upper"] is not None \
                and vals["lower"] >= vals["upper"]:
            raise ScenarioError(f"{w}: lower {vals['lower']} >= upper {vals['upper']}")
        out[str(j)] = LimitSpec(str(j), vals["lower"], vals["upper"], vals["velocity"],
                                vals["torque"], lt["source"])
    return out


def _inertias(t: Any, where: str) -> dict[str, InertiaSpec]:
    out = {}
    for j, it in _table(t, where).items():
        w = f"{where}.{j}"
        it = _table(it, w)
        _known(it, INERTIA_FIELDS, w)
        src = it.get("source")
        if not isinstance(src, str) or not src.strip():
            raise ScenarioError(f"{w}.source: a replaced inertia needs the source of its value")
        if ("mirror" in it) == ("inertia" in it):
            raise ScenarioError(f"{w}: give one of mirror (a joint) or inertia (6 numbers)")
        mirror = _str(it["mirror"], f"{w}.mirror") if "mirror" in it else None
        inertia = _vec(it["inertia"], f"{w}.inertia", 6) if "inertia" in it else None
        out[str(j)] = InertiaSpec(str(j), mirror, inertia, src)
    return out


def _postures(t: Any, where: str) -> PostureDefaults:
    t = _table(t, where)
    _known(t, POSTURE_FIELDS, where)
    table = wall = spacing = None
    if "table" in t:
        v = _vec(t["table"], f"{where}.table", 2)
        table = (v[0], v[1])
    if "wall" in t:
        v = _vec(t["wall"], f"{where}.wall", 2)
        wall = (v[0], v[1])
    if "hand_spacing" in t:
        hs = t["hand_spacing"]
        if not (isinstance(hs, list) and len(hs) == 2 and all(isinstance(x, str) for x in hs)):
            raise ScenarioError(f"{where}.hand_spacing: expected [\"right_joint\", "
                                f"\"left_joint\"]")
        spacing = (hs[0], hs[1])
    return PostureDefaults(
        table=table, wall=wall, hand_spacing=spacing,
        reach_reference=_joint_values(t.get("reach_reference", {}), f"{where}.reach_reference"),
        sitting_reference=_joint_values(t.get("sitting_reference", {}),
                                        f"{where}.sitting_reference"),
        source=str(t.get("source", "")))


def parse(raw: Any, base_dir: str | Path | None = None, where: str = "robot") -> RobotSpec:
    """Validate a robot table into a :class:`RobotSpec`.

    Validate a robot table into a :class:`RobotSpec` (URDF-dependent checks are
    :func:`repro.models.urdf.build`'s).

    Args:
        raw: the table (a dict, e.g. ``tomllib``'s).
        base_dir: directory relative paths start from (the scenario file's).
        where: field path prefix of the messages.

    Raises:
        ScenarioError: naming the offending field.
    """
    t = _table(raw, where)
    _known(t, FIELDS, where)
    base_dir = None if base_dir is None else Path(base_dir)
    if "urdf" not in t:
        raise ScenarioError(f"{where}.urdf: required (a URDF path; or give robot = \"<name>\" "
                            f"for a built-in model)")
    urdf = resolve_path(t["urdf"], f"{where}.urdf", base_dir)
    name = t.get("name", urdf.stem)
    name = _str(name, f"{where}.name")
    spec = RobotSpec(name=name, urdf=urdf)
    if "srdf" in t:
        spec.srdf = resolve_path(t["srdf"], f"{where}.srdf", base_dir)
    ref = t.get("reference")
    if isinstance(ref, str):
        if spec.srdf is None:
            raise ScenarioError(f"{where}.reference: {ref!r} names an SRDF configuration; give "
                                f"{where}.srdf (or a table {{ joints = ... }})")
        spec.reference = ref
    elif isinstance(ref, dict):
        _known(ref, ("name", "joints", "source"), f"{where}.reference")
        spec.reference = _str(ref.get("name", "reference"), f"{where}.reference.name")
        spec.reference_joints = _joint_values(ref.get("joints", {}), f"{where}.reference.joints")
        spec.reference_source = str(ref.get("source", ""))
    elif ref is not None:
        raise ScenarioError(f"{where}.reference: expected an SRDF configuration name or a "
                            f"table {{ name, joints, source }}, got {ref!r}")
    base = t.get("base", "spatial")
    if base not in BASES:
        raise ScenarioError(f"{where}.base: must be one of {', '.join(BASES)}; got {base!r}")
    spec.base = base
    if "mu" in t:
        spec.mu = _num(t["mu"], f"{where}.mu")
        if spec.mu < 0:
            raise ScenarioError(f"{where}.mu: must be >= 0")
        spec.mu_source = str(t.get("mu_source", ""))
    spec.locked = _joint_values(t.get("locked", {}), f"{where}.locked")
    pd_ = t.get("package_dirs", [])
    if not isinstance(pd_, list):
        raise ScenarioError(f"{where}.package_dirs: expected a list of directories")
    for i, d in enumerate(pd_):
        p = Path(_str(d, f"{where}.package_dirs[{i}]")).expanduser()
        if not p.is_absolute():
            p = (base_dir or Path.cwd()) / p
        if not p.is_dir():
            raise ScenarioError(f"{where}.package_dirs[{i}]: directory {str(p)!r} not found")
        spec.package_dirs.append(p.resolve())
    cs = _table(t.get("contacts", {}), f"{where}.contacts")
    for k, c in cs.items():
        spec.contacts[str(k)] = _contact(str(k), c, f"{where}.contacts.{k}")
    if "collision" in t:
        _collision(t["collision"], f"{where}.collision", spec)
    spec.limits = _limits(t.get("limits", {}), f"{where}.limits")
    spec.inertias = _inertias(t.get("inertias", {}), f"{where}.inertias")
    if "postures" in t:
        spec.postures = _postures(t["postures"], f"{where}.postures")
    spec.description = str(t.get("description", ""))
    srcs = t.get("sources", {})
    spec.sources = {str(k): str(v) for k, v in _table(srcs, f"{where}.sources").items()}
    raw_resolved = dict(t)
    raw_resolved["urdf"] = str(urdf)
    if spec.srdf is not None:
        raw_resolved["srdf"] = str(spec.srdf)
    raw_resolved["package_dirs"] = [str(p) for p in spec.package_dirs]
    raw_resolved["name"] = name
    spec.raw = raw_resolved
    return spec
