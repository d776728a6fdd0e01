"""``repro new-scenario ROBOT [--out FILE]``: write a commented scenario template.

``ROBOT`` is a model name (``repro list`` / ``repro.models.names()``) or a URDF path.

* A robot with hands and a stated table (``posture_defaults.table``: hrp2, hrp2_2d,
  talos, g1, icub) gets the paper's flexing motion: stand, lean both hands on the table,
  come back (three phases, the structure of ``experiments/scenarios/flexing-*.toml``).
* Any other legged robot (a quadruped, a URDF) gets a weight shift: every foot stays
  down while the centre of mass moves forward by a quarter of the distance to the
  front edge of the support polygon, from standing to standing, at rest at both ends.

For a URDF path the ``[robot]`` table is written too: the feet are inferred (the
lowest frame of each leaf chain of the kinematic tree, within 5 cm of the lowest one,
at the reference configuration: the SRDF's if one is found beside the URDF —
``<stem>.srdf`` in the same directory or in ``../srdf/`` — else the joint angles
closest to zero inside the limits), two feet get the sole rectangle of their collision
geometry's footprint, three or more feet are point contacts at the frame origins.
Every inferred value is written with a comment saying how it was obtained; edit them.
The written file is loaded and validated before the command returns.
"""

from __future__ import annotations

import argparse
import os
import re
from pathlib import Path

import numpy as np

from repro.errors import InputError, ScenarioError

HELP = "write a commented template scenario for a robot (model name or URDF path)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command's options."""
    p.add_argument("robot", help="model name (repro.models.names()) or a URDF file")
    p.add_argument("--out", default=None,
                   help="scenario file to write (default: ./<robot>-<motion>.toml)")
    p.add_argument("--srdf", default=None, help="SRDF with the reference configuration")
    p.add_argument("--reference", default=None, help="SRDF configuration name")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")


# ------------------------------------------------------------------ the robot table
def _srdf_beside(urdf: Path) -> Path | None:
    for c in (urdf.with_suffix(".srdf"), urdf.parent.parent / "srdf" / f"{urdf.stem}.srdf",
              urdf.parent / "srdf" / f"{urdf.stem}.srdf"):
        if c.is_file():
            return c
    return None


def _name(stem: str) -> str:
    n = re.sub(r"[^A-Za-z0-9_]+", "_", stem).strip("_") or "robot"
    return n


def _fmt(v) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float, np.floating)):
        x = float(v)
        return repr(round(x, 6)) if x != 0 else "0.0"
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_fmt(x)}" for k, x in v.items()) + " }"
    raise TypeError(type(v))


def _leaf_frames(robot) -> list[tuple[str, float]]:
    """(frame, z) of the lowest frame of each leaf joint's body at q0."""
    import pinocchio as pin

    m = robot.model
    d = m.createData()
    pin.framesForwardKinematics(m, d, robot.q0)
    parents = set(int(p) for p in m.parents[1:])
    out = []
    for jid in range(1, m.njoints):
        if jid in parents:
            continue
        fr = [(f.name, float(d.oMf[i].translation[2]), f.type != pin.FrameType.BODY)
              for i, f in enumerate(m.frames) if f.parentJoint == jid]
        if fr:  # the lowest; among equally low frames a body (link) frame
            n, z, _ = min(fr, key=lambda x: (round(x[1], 9), x[2]))
            out.append((n, z))
    return out


def _footprint(spec, frame: str):
    """Sole rectangle under a foot frame, from its collision geometry.

    Sole rectangle of the collision geometry of ``frame``'s body: (offset, corners)
    in the frame, or None when the body has no collision geometry.
    """
    import pinocchio as pin

    from repro.models.spec import erd_dir
    from repro.models.spheres import collada_axes

    full = pin.buildModelFromUrdf(str(spec.urdf))
    try:
        geom = pin.buildGeomFromUrdf(full, str(spec.urdf), pin.GeometryType.COLLISION,
                                     package_dirs=[str(spec.urdf.parent),
                                                   str(erd_dir().parent.parent)])
    except Exception:
        return None
    fid = full.getFrameId(frame)
    jid = full.frames[fid].parentJoint
    pts = []
    for g in geom.geometryObjects:
        if g.parentJoint != jid:
            continue
        geo = g.geometry
        if hasattr(geo, "vertices"):
            V = np.asarray(geo.vertices(), float) @ collada_axes(getattr(g, "meshPath", "")).T
        elif type(geo).__name__ == "Sphere":
            V = np.array([[0.0, 0.0, -float(geo.radius)]])
        elif type(geo).__name__ == "Box":
            h = np.asarray(geo.halfSide)
            V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h
        else:
            continue
        M = full.frames[fid].placement.actInv(g.placement)
        pts.append(V @ np.asarray(M.rotation).T + np.asarray(M.translation))
    if not pts:
        return None
    P = np.vstack(pts)
    z0 = P[:, 2].min()
    low = P[P[:, 2] < z0 + 0.005]
    x0, x1 = low[:, 0].min(), low[:, 0].max()
    y0, y1 = low[:, 1].min(), low[:, 1].max()
    if x1 - x0 < 0.02 or y1 - y0 < 0.02:
        return None
    off = [0.0, 0.0, float(z0)]
    corners = [[x1, y1, 0.0], [x1, y0, 0.0], [x0, y0, 0.0], [x0, y1, 0.0]]
    return off, corners


def urdf_table(urdf: Path, out_dir: Path, srdf: Path | None, reference: str | None
               ) -> tuple[dict, list[str], list[str]]:
    """The ``[robot]`` table of a URDF, with the feet inferred.

    The ``[robot]`` table of a URDF (feet inferred), its comment lines, and the foot
    contact names.
    """
    from repro.models import spec as _spec
    from repro.models import urdf as _urdf

    urdf = urdf.resolve()
    srdf = srdf.resolve() if srdf is not None else _srdf_beside(urdf)
    rel = lambda p: os.path.relpath(p, out_dir.resolve())  # noqa: E731
    table: dict = {"name": _name(urdf.stem), "urdf": rel(urdf), "base": "spatial"}
    notes = [f"robot: {urdf.name} (feet inferred by `repro new-scenario`: check them)"]
    if srdf is not None:
        table["srdf"] = rel(srdf)
        if reference is not None:
            table["reference"] = reference
    elif reference is not None:
        raise InputError("--reference: needs an SRDF (--srdf, or <stem>.srdf beside the URDF)")
    if srdf is None:  # joint angles closest to zero inside the limits (0.1 rad inside)
        import pinocchio as pin

        _urdf.check_urdf(_spec.parse(dict(table), out_dir, "robot"))
        m = pin.buildModelFromUrdf(str(urdf))
        q = {}
        for jid in range(1, m.njoints):
            j = m.joints[jid]
            if j.nq != 1:
                continue
            lo, up = float(m.lowerPositionLimit[j.idx_q]), float(m.upperPositionLimit[j.idx_q])
            q[m.names[jid]] = float(np.clip(0.0, lo + 0.1, up - 0.1)) if up - lo > 0.2 \
                else 0.5 * (lo + up)
        table["reference"] = {"name": "template", "joints": {k: v for k, v in q.items() if v},
                              "source": "repro new-scenario: joint angles closest to zero, "
                                        "0.1 rad inside the limits (edit)"}
    sp = _spec.parse(dict(table, collision={"spheres": [], "pairs": []}), out_dir, "robot")
    robot = _urdf.build(sp)
    leaves = _leaf_frames(robot)
    if not leaves:
        raise InputError(f"{urdf.name}: no leaf body found; write the [robot] table by hand")
    zmin = min(z for _, z in leaves)
    feet = [f for f, z in leaves if z < zmin + 0.05]
    contacts, names = {}, []
    if len(feet) == 2:
        for f in feet:
            fp = _footprint(sp, f)
            if fp is None:
                raise InputError(f"{urdf.name}: the foot {f!r} has no collision geometry to "
                                 f"take a sole from; give robot.contacts by hand")
            off, corners = fp
            n = f"{_name(f)}_sole"
            contacts[n] = {"frame": f, "role": "foot", "offset": off, "corners": corners,
                           "source": "footprint of the URDF collision geometry of " + f}
            names.append(n)
        notes.append("soles: footprint (vertices within 5 mm of the lowest point) of each "
                     "foot's collision geometry, in the foot frame")
    elif len(feet) >= 3:
        for f in feet:
            n = _name(f)
            contacts[n] = {"frame": f, "role": "foot", "source": f"point at the {f} frame"}
            names.append(n)
        notes.append("feet: point contacts at the lowest frame of each leg; the floor the "
                     "postures use is the plane through them at the reference")
    else:
        raise InputError(f"{urdf.name}: found {len(feet)} foot candidate ({feet}); give "
                         f"robot.contacts by hand")
    table["contacts"] = contacts
    try:
        _urdf.build(_spec.parse(dict(table, collision={"spheres": "urdf", "pairs": []}),
                                out_dir, "robot"))
        table["collision"] = {"spheres": "urdf", "pairs": []}
    except ScenarioError:
        table["collision"] = {"spheres": [], "pairs": []}
        notes.append("collision: the URDF's collision meshes could not be loaded; no spheres")
    return table, notes, names


# ------------------------------------------------------------------ the scenario text
def _robot_lines(table: dict) -> list[str]:
    out = ["[robot]"]
    for k in ("name", "urdf", "srdf", "reference", "base"):
        if k in table:
            out.append(f"{k} = {_fmt(table[k])}")
    for n, c in table["contacts"].items():
        out.append(f"[robot.contacts.{n}]")
        out += [f"{k} = {_fmt(v)}" for k, v in c.items()]
    out.append("[robot.collision]")
    out.append(f"spheres = {_fmt(table['collision']['spheres'])}   # enclosing spheres of the "
               f"URDF collision geometry")
    out.append("pairs = []   # e.g. [[\"*forearm*\", \"*thigh*\"]]: frame patterns that must "
               "not touch")
    return out


def flexing_text(robot, name: str) -> str:
    """The flexing template of a built-in robot with hands and a stated table."""
    planar = robot.base == "planar"
    h, d = robot.posture_defaults.table
    feet, hands = robot.role("foot"), robot.role("hand")
    n = "[0.0, 1.0]" if planar else "[0.0, 0.0, 1.0]"
    L = [
        f"# Template written by `repro new-scenario {robot.name}`: the paper's flexing motion",
        "# (Fig. 1): stand, lean the hands on a table, come back.  Every physical parameter",
        "# is fixed here before any solve; change them, then `repro solve THIS.toml --quick`.",
        f"name = {_fmt(name)}",
        f"description = \"{robot.name}: lean the hands on a table {h} m high, {d} m ahead, "
        f"come back\"",
        f"robot = {_fmt(robot.name)}",
        "duration = 3.0                     # [s]: 1 s reach, 1 s on the table, 1 s back",
        "", "[spline]", "degree = 3",
        "n_ctrl = 18                        # 15 spans of 0.2 s; switches 1 s, 2 s are knots",
        "", "[physics]",
        f"mu = {_fmt(robot.mu if robot.mu is not None else 0.3)}"
        + ("                           # the robot's stated friction coefficient"
           if robot.mu is not None else "                           # stated: the HRP-2 "
           "value (this robot states none)"),
        "beta = 1.0", "alpha = 1.0",
        "fmin = 1.0                         # [N] minimum normal force",
        "", "[postures.start]", 'posture = "half_sitting"', "time = 0.0",
        "[postures.lean_in]", 'posture = "hands_on_table"', "time = 1.0",
        f"params = {{ height = {h}, distance = {d} }}   # [m] the table top; hands ahead of "
        f"the feet",
        "[postures.lean_out]", 'posture = "hands_on_table"', "time = 2.0",
        f"params = {{ height = {h}, distance = {d} }}",
        "[postures.end]", 'posture = "half_sitting"', "time = 3.0",
        "", "[boundary]", 'start = "start"', 'end = "end"',
        "rest = true                        # zero velocity and acceleration at both ends", "",
    ]
    for f in feet:
        L += [f"[contacts.{f}]", f"frame = {_fmt(f)}", 'posture = "start"', f"normal = {n}"]
    for f in hands:
        L += [f"[contacts.{f}]", f"frame = {_fmt(f)}", 'posture = "lean_in"',
              f"normal = {n}           # the table top"]
    L += ["", "[[phases]]", "start = 0.0", "end = 1.0", f"contacts = {_fmt(feet)}",
          "[[phases]]", "start = 1.0", "end = 2.0", f"contacts = {_fmt(feet + hands)}",
          "[[phases]]", "start = 2.0", "end = 3.0", f"contacts = {_fmt(feet)}", ""]
    L += _numerics(planar, collision=bool(robot.collision_pairs), quick_ctrl=12 if not planar
                   else 15)
    return "\n".join(L) + "\n"


def _numerics(planar: bool, collision: bool, quick_ctrl: int | None,
              quick_drift: float = 3e-4) -> list[str]:
    L = ["[constraints]", 'method = "taylor"                  # the paper\'s Taylor rows',
         "order = 4", "intervals_per_span = 2"]
    if planar:
        L += ["drift_tolerance = 2e-5             # [m]", "", "[cost]", 'kind = "torque"', "",
              "[solver]", "max_iter = 500", "tol = 1e-6", 'hessian = "gauss-newton"', "",
              "[quick]", "[quick.spline]", f"n_ctrl = {quick_ctrl}", ""]
        return L
    L += ["drift_tolerance = 2e-5             # [m] band on the contacts' drift polynomials",
          "drift_continuation = [1e-3]        # [m] solve with 1 mm first, then warm-start",
          f"collision = {_fmt('exchange' if collision else 'none')}"
          "              # self-collision sphere pairs of the robot",
          "", "[cost]", 'kind = "torque"', "",
          "[solver]", "max_iter = 500", "tol = 1e-4", "acceptable_tol = 1e-3",
          'hessian = "gauss-newton"', "",
          "[quick]                            # `repro solve --quick`: coarse, for a first try"]
    if quick_ctrl is not None:
        L += ["[quick.spline]", f"n_ctrl = {quick_ctrl}"]
    L += ["[quick.constraints]",
          f"drift_tolerance = {quick_drift:g}             # [m] looser band; the verification "
          "measures the true drift (tolerance 1e-4 m)",
          "[quick.solver]", "max_iter = 300", ""]
    return L


def weight_shift_text(robot, name: str, table: dict | None, notes: list[str],
                      feet: list[str], source_hint: str) -> str:
    """The weight-shift template (feet only)."""
    from repro import postures

    hs = postures.get("standing", robot)
    c = np.mean([hs.reached[f].mean(axis=0) for f in feet], axis=0)
    xmax = float(hs.support_polygon[:, 0].max())
    com_x = float(hs.com[0] + 0.25 * (xmax - 0.02 - hs.com[0]))
    L = [f"# Template written by `repro new-scenario {source_hint}`: a weight shift.  Every",
         "# foot stays down while the centre of mass moves forward by a quarter of its",
         "# distance to the front of the support polygon (2 cm margin), from standing to",
         "# standing.  Every physical parameter is fixed here before any solve; change",
         "# them, then `repro solve THIS.toml --quick`.  To add hands, declare contacts of",
         "# role \"hand\" in the robot table and key postures with hand targets.",
         *[f"# {x}" for x in notes],
         f"name = {_fmt(name)}",
         f"description = \"{robot.name}: shift the weight forward by "
         f"{com_x - hs.com[0]:.3f} m, feet down\"",
         "duration = 1.5                     # [s]"]
    if table is None:
        L.append(f"robot = {_fmt(robot.name)}")
    L += ["", "[spline]", "degree = 3", "n_ctrl = 9                         # 6 spans of 0.25 s",
          "", "[physics]",
          f"mu = {_fmt(robot.mu if robot.mu is not None else 0.5)}" + (
              "" if robot.mu is not None else
              "                          # stated: a rubber foot on a floor (the robot "
              "states none)"),
          "beta = 1.0", "alpha = 1.0", "fmin = 1.0                         # [N]", "",
          "[postures.start]", 'posture = "standing"', "time = 0.0",
          "[postures.end]                     # a target list: feet where start puts them",
          "time = 1.5", 'reference = "start"',
          f"com_x = {com_x:.4f}                    # [m] CoM x imposed (start: "
          f"{hs.com[0]:.4f} m; feet centre x {c[0]:.4f} m)",
          "targets = [" + ", ".join(f'{{ contact = "{f}" }}' for f in feet) + "]",
          "", "[boundary]", 'start = "start"', 'end = "end"', "rest = true", ""]
    for f in feet:
        L += [f"[contacts.{f}]", f"frame = {_fmt(f)}", 'posture = "start"',
              "normal = [0.0, 0.0, 1.0]"]
    L += ["", "[[phases]]", "start = 0.0", "end = 1.5", f"contacts = {_fmt(feet)}", ""]
    L += _numerics(False, collision=bool(robot.collision_pairs), quick_ctrl=None,
                   quick_drift=5e-5)
    if table is not None:
        L += _robot_lines(table)
    return "\n".join(L) + "\n"


def template(robot_arg: str, out: Path, srdf: str | None = None,
             reference: str | None = None) -> str:
    """The template text for a model name or a URDF path.

    The template text for ``robot_arg`` (a model name or a URDF path), to be written
    at ``out`` (relative paths are written from its directory).
    """
    from repro import models

    p = Path(robot_arg)
    if robot_arg in models.names():
        robot = models.load(robot_arg)
        if robot.role("hand") and robot.posture_defaults.table is not None:
            return flexing_text(robot, f"flexing-{robot.name}")
        return weight_shift_text(robot, f"weight-shift-{robot.name}", None, [],
                                 robot.role("foot"), robot.name)
    if p.suffix.lower() != ".urdf" and not p.is_file():
        raise InputError(f"robot: {robot_arg!r} is neither a model "
                         f"({', '.join(models.names())}) nor a URDF file")
    if not p.is_file():
        raise InputError(f"robot: URDF file {str(p)!r} not found")
    table, notes, feet = urdf_table(p, out.parent, None if srdf is None else Path(srdf),
                                    reference)
    from repro.models import spec as _spec
    from repro.models import urdf as _urdf

    robot = _urdf.build(_spec.parse(table, out.parent, "robot"))
    return weight_shift_text(robot, f"weight-shift-{table['name']}", table, notes, feet,
                             p.name)


def run(args: argparse.Namespace) -> int:
    """Run the command; returns its exit code."""
    from repro.app.commands.solve import read_scenario

    stem = Path(args.robot).stem if args.robot.lower().endswith(".urdf") else args.robot
    out = Path(args.out) if args.out else Path.cwd() / f"{stem}-scenario.toml"
    if out.is_dir():
        raise InputError(f"--out: {str(out)!r} is a directory; give a file name")
    if out.exists() and not args.force:
        raise InputError(f"--out: {str(out)!r} exists (use --force to overwrite)")
    if not out.parent.is_dir():
        raise InputError(f"--out: directory {str(out.parent)!r} not found")
    text = template(args.robot, out, args.srdf, args.reference)
    out.write_text(text, encoding="utf-8")
    sc = read_scenario(out)  # the template loads and validates as written
    print(f"wrote {out} (scenario {sc.name!r}, robot {sc.robot}, {len(sc.phases)} phase(s)); "
          f"next: repro solve {out} --quick")
    return 0
