"""The jet-graph derivative paths in ``make bench-dynamics`` (section ``jets``).

Compiled Taylor rows and exact curvature against today's CasADi virtual-machine path,
measured in the same run.

Per robot (planar hrp2_2d, HRP-2, TALOS) at a motion's resolution, with three
flexing-like contact phases, in subprocesses with a fresh temporary compiled-code cache
(never the user's): a *cold* process builds and compiles every library (wall and CPU time
of the compiler), a *warm* process loads them.  Rows:

* ``torques``: TorquePolynomials' Taylor rows (order n) — today's path
  (``casadi_backend="vm"``), the jet graphs in the VM (``"jets"``) and compiled
  (``"compiled"``, cold and warm): build/load time, values, values + Jacobian blocks
  (medians, CPU time), the ratio to today's path, and the largest relative difference
  of the values and blocks from today's;
* ``curvature``: the exact Hessian blocks of the torque rows (Chebyshev nodes: order-0
  graphs; Taylor: order-n graphs) — SX operations, build time and evaluation time, or the
  refusal (GraphTooLargeError) with its estimate;
* ``kinematics`` (3D robots): contact pose residual rows and sphere-pair distances as
  Taylor polynomials (:class:`~repro.dynamics.kinematic_taylor.KinematicTaylorPolynomials`,
  compiled) against the Chebyshev evaluators of today (Pinocchio per node), and their
  curvature maps compiled against the same maps in the VM (the node-Hessian CasADi map
  the transcription uses today).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np


def _median(f, repeat: int) -> float:
    """Median CPU time [s] of ``repeat`` calls (the machine is shared: CPU, not wall)."""
    ts = []
    for _ in range(repeat):
        c0 = time.process_time()
        f()
        ts.append(time.process_time() - c0)
    return float(np.median(ts))


def _phase(robot, q, names, intervals):
    """The closed-form phase (Eqs. 9-15, μ = 0.3) of a 3D robot.

    For a planar robot (two points per sole: Ω of the 3D closed form is singular) the
    minimum-norm world force map F = -pinv(G) D2 of the same points.
    """
    from repro.dynamics.kinematics import contact_point_positions
    from repro.dynamics.paths import ContactPhase, closed_form_phase

    if getattr(robot, "base", "") != "planar":
        return closed_form_phase(robot, q, names, intervals, mu=0.3)
    frames = [robot.contact_frames[n] for n in names]
    pos = contact_point_positions(robot, q, frames)
    G = np.zeros((6, 3 * len(pos)))
    for i, p in enumerate(pos):
        G[:3, 3 * i:3 * i + 3] = [[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]]
        G[3:, 3 * i:3 * i + 3] = np.eye(3)
    return ContactPhase(points=frames, force_map=-np.linalg.pinv(G), intervals=intervals)


def _case(spec: dict[str, Any]):
    from repro import models
    from repro.curves.bspline import BSpline

    robot = models.load(spec["robot"])
    spline = BSpline(3, spec["n_ctrl"], spec["duration"])
    bp = spline.breakpoints
    edges = np.unique(np.concatenate([np.linspace(bp[i], bp[i + 1], spec["per_span"] + 1)
                                      for i in range(len(bp) - 1)]))
    rng = np.random.default_rng(spec["seed"])
    P = robot.q0[None, :] + spec["amp"] * rng.standard_normal((spec["n_ctrl"], robot.nq))
    N = len(edges) - 1
    feet = [n for n in robot.contact_frames if "sole" in n]
    hands = [n for n in robot.contact_frames if "hand" in n]
    a, b = N * 3 // 10, N * 7 // 10
    phases = []
    for lo, hi, names in ((0, a, feet), (a, b, feet + hands), (b, N, feet)):
        q = spline.evaluate(P, edges[lo:lo + 1])[0]
        phases.append(_phase(robot, q, names, list(range(lo, hi))))
    return robot, spline, edges, P, phases


def _rel(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(np.max(np.abs(b)), 1e-300))


def _torques(spec, robot, spline, edges, P, phases, out: dict[str, Any]) -> None:
    from repro.dynamics.paths import TorquePolynomials

    r, n = spec["repeat"], spec["order"]
    backends = ["compiled"] if spec["stage"] == "warm" else ["vm", "jets", "compiled"]
    ref = None
    for be in backends:
        t0 = time.perf_counter()
        tp = TorquePolynomials(robot, spline, edges, n, path="casadi", phases=phases,
                               casadi_backend=be)
        rec: dict[str, Any] = {"build_s": time.perf_counter() - t0}
        vals, blocks = tp.jacobian_blocks(P)
        rec["values_s"] = _median(lambda tp=tp: tp.values(P), r)
        rec["jacobian_s"] = _median(lambda tp=tp: tp.jacobian_blocks(P), r if be != "vm" else 3)
        rec["jacobian_instructions"] = int(tp.casadi_jac_nodes)
        if be == "vm":
            ref = (vals.coefficients, blocks)
        else:
            rec["backend"] = tp.jet_backend
            libs = [f.library for f in tp.jets.functions()]
            rec["source"] = sorted({lib.source for lib in libs})
            rec["compile_s"] = sum(lib.compile_s for lib in libs if lib.source == "built")
            rec["compile_cpu_s"] = sum(lib.compile_cpu_s for lib in libs
                                       if lib.source == "built")
            rec["graph_s"] = sum(lib.build_s for lib in libs)
            rec["c_mb"] = sum(lib.c_bytes for lib in libs) / 1e6
            rec["load_s"] = sum(lib.load_s for lib in libs)
            if ref is not None:
                rec["values_rel_diff"] = _rel(vals.coefficients, ref[0])
                rec["jacobian_rel_diff"] = _rel(blocks, ref[1])
        out[f"torques/{be}"] = rec


def _curvature(spec, robot, spline, edges, P, phases, out: dict[str, Any]) -> None:
    from repro.dynamics.paths import TorquePolynomials
    from repro.errors import GraphTooLargeError

    n = spec["order"]
    rng = np.random.default_rng(spec["seed"])
    for label, kw in (("chebyshev", {"path": "chebyshev"}),
                      ("taylor", {"path": "casadi", "casadi_backend": "compiled"})):
        tp = TorquePolynomials(robot, spline, edges, n, phases=phases, **kw)
        mu = rng.standard_normal((tp.n_intervals, n + 1, tp.n_out))
        rec: dict[str, Any] = {}
        t0 = time.perf_counter()
        try:
            tp.curvature(P, mu, backend="compiled")
        except GraphTooLargeError as err:
            rec.update(refused=str(err), curvature_estimate=err.estimate, limit=err.limit)
        rec["first_call_s"] = time.perf_counter() - t0
        jets = tp._curvature_jets[("compiled", label == "chebyshev")]
        lib = jets.free.curvature_library
        info = lib.info if lib is not None else {}
        rec.update({k: info[k] for k in ("gradient_instructions", "curvature_estimate",
                                         "curvature_instructions", "curvature_blocks",
                                         "curvature_s") if k in info})
        if lib is not None:
            rec["source"] = lib.source
            rec["compile_cpu_s"] = lib.compile_cpu_s
            rec["eval_s"] = _median(lambda tp=tp, mu=mu: tp.curvature(P, mu), spec["repeat"])
        out[f"curvature/{label}"] = rec


def _kinematics(spec, robot, spline, edges, P, out: dict[str, Any]) -> None:
    from repro.contact.pose import PosePolynomials, pose_residuals, targets_at
    from repro.dynamics import jet_graphs as jg
    from repro.dynamics.collision import DistancePolynomials, sphere_pairs
    from repro.dynamics.kinematic_taylor import KinematicTaylorPolynomials

    n, r = spec["order"], spec["repeat"]
    q0 = spline.evaluate(P, np.zeros(1))[0]
    contacts = [c for c in robot.contact_frames if "sole" in c or "hand" in c]
    targets = targets_at(robot, q0, contacts)
    pairs = sphere_pairs(robot)[:spec["pairs"]] if spec["pairs"] else sphere_pairs(robot)
    cheb_pose = PosePolynomials(robot, spline, edges, n, targets)
    cheb_dist = DistancePolynomials(robot, spline, edges, n, pairs)
    desc = {"targets": [[t.contact, t.kind, t.position, t.rotation, t.local_point]
                        for t in targets]}
    makers = {
        "pose": (cheb_pose, lambda: KinematicTaylorPolynomials(
            robot, spline, edges, n, lambda q: pose_residuals(robot, q, targets),
            cheb_pose.kin.n_rows, cheb_pose.support, desc, "pose residuals")),
        "distances": (cheb_dist, lambda: KinematicTaylorPolynomials.for_distances(
            robot, spline, edges, n, pairs))}
    rng = np.random.default_rng(spec["seed"])
    for name, (cheb, make) in makers.items():
        t0 = time.perf_counter()
        kt = make()
        rec: dict[str, Any] = {"load_s": time.perf_counter() - t0, "n_out": kt.n_out,
                               "source": kt.jet.library.source,
                               "compile_cpu_s": kt.jet.library.compile_cpu_s,
                               "jacobian_instructions": kt.jet.info["jacobian_instructions"]}
        kt.jacobian_blocks(P)
        rec["taylor_values_s"] = _median(lambda kt=kt: kt.values(P), r)
        rec["taylor_jacobian_s"] = _median(lambda kt=kt: kt.jacobian_blocks(P), r)
        cheb.jacobian_blocks(P)
        rec["chebyshev_values_s"] = _median(lambda c=cheb: c.values(P), r)
        rec["chebyshev_jacobian_s"] = _median(lambda c=cheb: c.jacobian_blocks(P), r)
        mu = rng.standard_normal((kt.n_intervals, n + 1, kt.n_out))
        kt.curvature(P, mu)
        rec["taylor_curvature_s"] = _median(lambda kt=kt, mu=mu: kt.curvature(P, mu), r)
        rec["taylor_curvature_instructions"] = kt.jet.curvature_library.info[
            "curvature_instructions"]
        fn = (lambda q: pose_residuals(robot, q, targets)) if name == "pose" else None
        node_jets = {}
        for be in ("compiled",) if spec["stage"] == "warm" else ("vm", "compiled"):
            node_jets[be] = (jg.distances(robot, 0, pairs, be) if name == "distances" else
                             jg.configuration_map(robot, 0, "pose residuals", fn, kt.n_out,
                                                  desc, be))
            cheb_obj = cheb._cheb if name == "distances" else cheb.cheb
            cheb_obj.curvature(P, mu, node_jets[be])
            rec[f"chebyshev_curvature_{be}_s"] = _median(
                lambda o=cheb_obj, j=node_jets[be], mu=mu: o.curvature(P, mu, j), r)
        out[f"kinematics/{name}"] = rec


def child(spec: dict[str, Any]) -> dict[str, Any]:
    """One stage (``cold`` or ``warm``) of one robot (run in a subprocess)."""
    os.environ["REPRO_CACHE"] = spec["cache"]
    robot, spline, edges, P, phases = _case(spec)
    out: dict[str, Any] = {"n_intervals": len(edges) - 1, "nq": robot.nq,
                           "n_params": spline.n_ctrl * robot.nq}
    if spec["torques"]:
        _torques(spec, robot, spline, edges, P, phases, out)
        if spec["stage"] == "cold":
            _curvature(spec, robot, spline, edges, P, phases, out)
    if spec["kinematics"]:
        _kinematics(spec, robot, spline, edges, P, out)
    return out


def run_robot(spec: dict[str, Any]) -> dict[str, Any]:
    """Cold then warm stage of one robot in subprocesses sharing a temporary cache."""
    cache = tempfile.mkdtemp(prefix="repro-bench-jets-")
    res = {}
    try:
        for stage in ("cold", "warm"):
            s = {**spec, "stage": stage, "cache": cache}
            code = ("import json, sys; from repro.studies.bench_jets import child; "
                    "print('@@' + json.dumps(child(json.loads(sys.argv[1]))))")
            t0 = time.perf_counter()
            p = subprocess.run([sys.executable, "-c", code, json.dumps(s)], capture_output=True,
                               text=True, env={**os.environ, "OMP_NUM_THREADS": "1",
                                               "OPENBLAS_NUM_THREADS": "1"}, check=False)
            line = [x for x in p.stdout.splitlines() if x.startswith("@@")]
            if p.returncode != 0 or not line:
                raise RuntimeError(f"bench-jets child failed ({s}):\n{p.stderr[-3000:]}")
            res[stage] = json.loads(line[-1][2:])
            res[stage]["subprocess_wall_s"] = time.perf_counter() - t0
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    return res


def rows(robot: str, res: dict[str, Any], add) -> dict[str, float]:
    """Table rows of one robot's results and the summary numbers.

    Args:
        robot: the robot's name.
        res: :func:`run_robot`'s result.
        add: ``add(section, robot, path, metric, value, unit, note=...)`` appends a row.
    """
    cold, warm = res["cold"], res["warm"]
    summ: dict[str, float] = {}
    if "torques/vm" in cold:
        summ.update(_torque_rows(robot, cold, warm, add))
    _kinematic_rows(robot, cold, warm, add, summ)
    return summ


def _torque_rows(robot, cold, warm, add) -> dict[str, float]:
    vm = cold["torques/vm"]
    summ: dict[str, float] = {}
    case = f"{cold['n_intervals']} intervals, nq {cold['nq']}"
    for label, rec in (("today (casadi vm)", vm), ("jets (vm)", cold["torques/jets"]),
                       ("compiled (cold)", cold["torques/compiled"]),
                       ("compiled (warm)", warm["torques/compiled"])):
        add("jets", robot, label, "build / load", rec["build_s"], "s", note=case)
        add("jets", robot, label, "values", rec["values_s"] * 1e3, "ms", note="CPU time")
        add("jets", robot, label, "values + Jacobian", rec["jacobian_s"] * 1e3, "ms",
            note="CPU time")
        if rec is not vm:
            add("jets", robot, label, "ratio of values + Jacobian to today's",
                rec["jacobian_s"] / vm["jacobian_s"], "x", note="same run")
        if "jacobian_rel_diff" in rec:
            add("jets", robot, label, "max relative difference from today's (values, Jacobian)",
                max(rec["values_rel_diff"], rec["jacobian_rel_diff"]), "1")
        add("jets", robot, label, "SX operations of the Jacobian graph(s) (free dynamics)",
            rec["jacobian_instructions"], "count")
    cc = cold["torques/compiled"]
    add("jets", robot, "compiled (cold)", "compile wall / CPU", cc["compile_s"], "s",
        note=f"CPU {cc['compile_cpu_s']:.1f} s, {cc['c_mb']:.1f} MB of C, graphs "
             f"{cc['graph_s']:.1f} s")
    add("jets", robot, "compiled (warm)", "load from cache", warm["torques/compiled"]["load_s"],
        "s")
    summ[f"jets_{robot}_jacobian_ratio_compiled"] = (warm["torques/compiled"]["jacobian_s"]
                                                     / vm["jacobian_s"])
    summ[f"jets_{robot}_compiled_jacobian_ms"] = warm["torques/compiled"]["jacobian_s"] * 1e3
    summ[f"jets_{robot}_today_jacobian_ms"] = vm["jacobian_s"] * 1e3
    summ[f"jets_{robot}_cold_compile_cpu_s"] = cc["compile_cpu_s"]
    summ[f"jets_{robot}_rel_diff"] = max(cc["values_rel_diff"], cc["jacobian_rel_diff"])
    for label in ("chebyshev", "taylor"):
        rec = cold.get(f"curvature/{label}")
        if rec is None:
            continue
        path = f"torque curvature ({label})"
        if "refused" in rec:
            add("curvature", robot, path, "refused: estimated SX operations",
                rec.get("curvature_estimate", np.nan), "count", note=rec["refused"][:160])
            summ[f"curvature_{robot}_{label}_refused"] = 1.0
            continue
        add("curvature", robot, path, "SX operations", rec["curvature_instructions"], "count",
            note=f"estimate {rec['curvature_estimate']}, {rec['curvature_blocks']} block(s)")
        add("curvature", robot, path, "graph build", rec["curvature_s"], "s",
            note=f"compile CPU {rec['compile_cpu_s']:.1f} s")
        add("curvature", robot, path, "evaluation", rec["eval_s"] * 1e3, "ms", note="CPU time")
        summ[f"curvature_{robot}_{label}_ms"] = rec["eval_s"] * 1e3
    return summ


def _kinematic_rows(robot, cold, warm, add, summ) -> None:
    for name in ("pose", "distances"):
        rec = warm.get(f"kinematics/{name}")
        if rec is None:
            continue
        crec = cold[f"kinematics/{name}"]
        path = f"{name} ({rec['n_out']} rows)"
        for what in ("values", "jacobian"):
            add("kinematics", robot, path, f"taylor compiled {what}", rec[f"taylor_{what}_s"] * 1e3,
                "ms", note="CPU time")
            add("kinematics", robot, path, f"chebyshev (Pinocchio) {what}",
                rec[f"chebyshev_{what}_s"] * 1e3, "ms", note="today's evaluator")
        add("kinematics", robot, path, "taylor curvature (compiled)",
            rec["taylor_curvature_s"] * 1e3, "ms",
            note=f"{rec['taylor_curvature_instructions']} SX operations")
        vm_s, comp_s = crec["chebyshev_curvature_vm_s"], rec["chebyshev_curvature_compiled_s"]
        add("kinematics", robot, path, "chebyshev curvature map, VM (today)", vm_s * 1e3, "ms")
        add("kinematics", robot, path, "chebyshev curvature map, compiled", comp_s * 1e3, "ms",
            note=f"ratio {comp_s / vm_s:.2f} to the VM")
        add("kinematics", robot, path, "compile CPU (cold)", crec["compile_cpu_s"], "s")
        summ[f"kin_{robot}_{name}_curvature_ratio"] = comp_s / vm_s


__all__ = ["child", "rows", "run_robot"]
