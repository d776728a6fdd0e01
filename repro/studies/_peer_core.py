"""The ``repro`` side of the peer comparison, solved by the one motion core.

A :class:`repro.peers.PeerProblem` is solved by :mod:`repro.motion`, like every other
motion of the suite.

A peer problem (a fixed-base arm, rest to rest, position/velocity limits on the control
points, continuous torque limits, cost ∫ Σ q̈² dt) becomes a scenario of a fixed-base
robot registered for it (``peer-<name>``, :func:`peer_robot`): two ``configuration``
key postures (the problem's start and goal, no IK), ``boundary.rest = "velocity"``
(q and q̇ = 0 at both ends: exactly Drake's AddPathPositionConstraint and
AddPathVelocityConstraint at s = 0, 1, the problem's definition; q̈ is free), the
``acceleration`` cost, torque rows of the chosen method (``taylor``, the paper's Taylor
rows; ``taylor_model``, tightened by rigorous margins until certified) on
``per_span`` intervals per knot span, and the exact Lagrangian Hessian (small enough
for a 6-joint arm: :meth:`repro.motion.transcription.Transcription.check_exact_hessian`).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from repro import models
from repro.errors import InputError
from repro.motion import problem, scenario, solve
from repro.peers.problems import PeerProblem, initial_control_points
from repro.peers.solution import PeerSolution

__all__ = ["peer_robot", "peer_scenario", "solve_peer"]


def peer_robot(prob: PeerProblem) -> str:
    """Register the problem's fixed-base arm as a robot (``peer-<name>``); its name."""
    name = f"peer-{prob.name}"

    def loader() -> models.RobotModel:
        return models.RobotModel(
            name=name, model=prob.model, freeflyer_model=prob.model, base="fixed",
            q0=np.asarray(prob.q_start, dtype=float), lower=prob.lower, upper=prob.upper,
            velocity_limit=prob.velocity_limit, torque_limit=prob.torque_limit,
            joint_names=list(prob.joint_names), contact_frames={}, collision_spheres={},
            sources=dict(prob.sources),
            references={"start": np.asarray(prob.q_start, dtype=float),
                        "goal": np.asarray(prob.q_goal, dtype=float)})

    if name in models.names():
        models.unregister(name)
    models.register(name, loader, definition=f"repro.peers.problems: {prob.name}")
    return name


def peer_scenario(prob: PeerProblem, method: str = "taylor", order: int = 4,
                  per_span: int = 4, expansion: str = "start", max_rounds: int = 6,
                  inflate: float = 1.25, certify_order: int | None = None,
                  certify_max_depth: int = 6, solver: dict[str, Any] | None = None
                  ) -> scenario.Scenario:
    """The scenario of a peer problem (module docstring)."""
    robot = peer_robot(prob)
    raw = {
        "name": f"peer-{prob.name}", "description": prob.description, "robot": robot,
        "duration": float(prob.duration),
        "spline": {"degree": int(prob.degree), "n_ctrl": int(prob.n_ctrl)},
        "postures": {"start": {"posture": "configuration", "time": 0.0,
                               "params": {"reference": "start"}},
                     "goal": {"posture": "configuration", "time": float(prob.duration),
                              "params": {"reference": "goal"}}},
        "boundary": {"start": "start", "end": "goal", "rest": "velocity"},
        "constraints": {"method": method, "order": int(order),
                        "intervals_per_span": int(per_span), "expansion": expansion,
                        "friction": False, "contact": "none", "collision": "none",
                        "margin_rounds": int(max_rounds), "margin_inflate": float(inflate),
                        "certify_order": int(order + 2 if certify_order is None
                                             else certify_order),
                        "certify_max_depth": int(certify_max_depth)},
        "cost": {"kind": "acceleration"},
        "solver": {"hessian": "exact", "max_iter": 500, "tol": 1e-8,
                   **(solver or {})},
    }
    return scenario.from_dict(raw)


def solve_peer(prob: PeerProblem, method: str = "taylor", order: int = 4, per_span: int = 4,
               expansion: str = "start", **kwargs: Any) -> PeerSolution:
    """Solve a peer problem with the motion core: the comparison's :class:`PeerSolution`.

    ``build_time``: the problem and its evaluators; ``solve_time``: IPOPT and the outer
    loops, the margin loop's certificates included.
    """
    sc = peer_scenario(prob, method, order, per_span, expansion, **kwargs)
    t0 = time.perf_counter()
    pb = problem.build(sc)
    # the initial guess shared by every tool of the comparison (the straight line of the
    # control points from q_start to q_goal), not the core's key-posture interpolation
    x0 = initial_control_points(prob)
    if not np.allclose(x0[pb.fixed], pb.x0[pb.fixed], atol=1e-12):
        raise InputError("peer problem: the shared guess does not hold the boundary postures")
    pb.x0 = x0
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    sol = solve.solve(pb)
    elapsed = time.perf_counter() - t0
    params = {"order": int(order), "intervals": int(pb.n_intervals), "expansion": expansion}
    extra: dict[str, Any] = {"ipopt_time": float(sol.solve_time), "edges": pb.edges.copy(),
                             "status_class": sol.status_class}
    if method == "taylor_model":
        mr = sol.extras.get("margin_rounds")
        params["rounds"] = int(sol.extras.get("solves", 1))
        extra["rounds"] = [] if mr is None else mr.to_dict("records")
    return PeerSolution(prob.name, "repro", method, "IPOPT", params, np.asarray(sol.P),
                        bool(sol.success), sol.status, build, elapsed, int(sol.iterations),
                        float(sol.cost), float(prob.duration), extra=extra)
