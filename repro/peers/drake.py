"""Drake's ``KinematicTrajectoryOptimization`` on a :class:`~repro.peers.problems.PeerProblem`.

Optional dependency: ``pip install -e .[peers]`` (``drake``).  Nothing else in
the suite imports this module; :func:`available` tells whether Drake is there.

Export (one function per step, all from the problem's numbers):

* :func:`build_plant`: URDF from :func:`repro.peers.urdf.urdf_from_problem`,
  parsed into a continuous ``MultibodyPlant`` (the ``<transmission>`` elements
  give one actuator per joint), the root welded to the world, gravity set to
  the model's ``gravity`` [m/s²];
* :func:`solve`: ``KinematicTrajectoryOptimization(n_joints, n_ctrl,
  spline_order = degree + 1)`` (Drake's default clamped uniform knots on the
  normalised time s ∈ [0, 1], so q(t) = r(t / T) has exactly ``repro``'s
  B-spline basis and control points), duration fixed by
  ``AddDurationConstraint(T, T)``, ``AddPositionBounds`` and
  ``AddVelocityBounds`` (control points of r and r', like the convex-hull
  rows of :meth:`repro.curves.bspline.BSpline.limit_constraints`), rest-to-rest by
  ``AddPathPositionConstraint`` / ``AddPathVelocityConstraint`` at s = 0 and 1,
  torques by ``AddEffortBoundsAtNormalizedTimes`` at N uniform normalised
  times (endpoints included), and the cost ∫_0^T Σ q̈² dt as the exact quadratic
  form of the control points (``prog.AddQuadraticCost`` with the Gram matrix of
  :meth:`repro.curves.bspline.BSpline.gram`, the same matrix the ``repro`` NLP uses;
  Drake's own ``AddPathEnergyCost`` is an upper bound of ∫|r'|² ds, another cost).
  Duration is a decision variable of Drake's program pinned to T.

Solvers: ``"default"`` (Drake's choice, ``ChooseBestSolver``: SNOPT when the
wheel ships it) and ``"ipopt"``, with Drake's default options for each.
"""

from __future__ import annotations

import time
from functools import cache

import numpy as np

from repro.errors import InputError, NotFoundError
from repro.peers.problems import PeerProblem, initial_control_points
from repro.peers.solution import PeerSolution
from repro.peers.urdf import urdf_from_problem

__all__ = ["available", "version", "build_plant", "inverse_dynamics", "solve", "SOLVERS"]

SOLVERS = ("default", "ipopt", "snopt")


def available() -> bool:
    """Whether ``pydrake`` can be imported."""
    try:
        import pydrake  # noqa: F401
    except ImportError:
        return False
    return True


def version() -> str:
    """Drake's version string (of the installed ``drake`` distribution)."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as _version

    try:
        return _version("drake")
    except PackageNotFoundError:
        return "unknown (pydrake not installed from PyPI)"


def build_plant(prob: PeerProblem):
    """The problem's robot as a finalised continuous ``MultibodyPlant`` from its URDF.

    Returns:
        (plant, context) with positions in the problem's joint order.

    Raises:
        InputError: Drake orders the positions differently from the problem
            (not expected for a chain written by :func:`urdf_from_model`).
    """
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(time_step=0.0)
    Parser(plant).AddModelsFromString(urdf_from_problem(prob), "urdf")
    plant.mutable_gravity_field().set_gravity_vector(
        np.asarray(prob.model.gravity.linear, dtype=float))
    plant.Finalize()
    order = [plant.GetJointByName(n).position_start() for n in prob.joint_names]
    if order != list(range(prob.n_joints)) or plant.num_positions() != prob.n_joints \
            or plant.num_actuators() != prob.n_joints:
        raise InputError(f"problem {prob.name!r}: Drake's position/actuator layout differs "
                         f"from the problem's joint order {order}")
    return plant, plant.CreateDefaultContext()


def inverse_dynamics(plant, context, q, v, a) -> np.ndarray:
    """Drake's τ = M(q) a + C(q, v) v + g(q) [N·m].

    ``CalcInverseDynamics`` with the force-element contribution (gravity)
    computed by ``CalcForceElementsContribution``.
    """
    from pydrake.multibody.tree import MultibodyForces

    plant.SetPositions(context, np.asarray(q, dtype=float))
    plant.SetVelocities(context, np.asarray(v, dtype=float))
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    return np.asarray(plant.CalcInverseDynamics(context, np.asarray(a, dtype=float), forces))


@cache
def _solver(name: str):
    from pydrake.solvers import IpoptSolver, SnoptSolver

    if name == "ipopt":
        return IpoptSolver()
    if name == "snopt":
        return SnoptSolver()
    return None


def solve(prob: PeerProblem, n_samples: int, solver: str = "default",
          plant_and_context=None) -> PeerSolution:
    """Solve ``prob`` with torque limits at ``n_samples`` uniform normalised times.

    Args:
        prob: the problem.
        n_samples: number of sample times s_i = i / (N - 1), i = 0..N-1 (N >= 2).
        solver: ``"default"`` (Drake's choice), ``"ipopt"`` or ``"snopt"``.
        plant_and_context: reuse a plant from :func:`build_plant`.

    Returns:
        :class:`PeerSolution` (``success`` False when the solver fails; the
        last iterate is returned then).

    Raises:
        InputError: bad ``n_samples``; NotFoundError: unknown ``solver`` or one
        that this Drake build lacks.
    """
    from pydrake.planning import KinematicTrajectoryOptimization
    from pydrake.solvers import ChooseBestSolver, MakeSolver

    if isinstance(n_samples, bool) or not isinstance(n_samples, int | np.integer) \
            or n_samples < 2:
        raise InputError(f"n_samples must be an integer >= 2, got {n_samples!r}")
    if solver not in SOLVERS:
        raise NotFoundError("Drake solver", solver, SOLVERS)
    t0 = time.perf_counter()
    plant, context = plant_and_context or build_plant(prob)
    n, T = prob.n_joints, prob.duration
    spline = prob.spline
    trajopt = KinematicTrajectoryOptimization(n, prob.n_ctrl, spline_order=prob.degree + 1,
                                              duration=T)
    prog = trajopt.get_mutable_prog()
    trajopt.AddDurationConstraint(T, T)
    trajopt.AddPositionBounds(prob.lower, prob.upper)
    trajopt.AddVelocityBounds(-prob.velocity_limit, prob.velocity_limit)
    zero = np.zeros(n)
    trajopt.AddPathPositionConstraint(prob.q_start, prob.q_start, 0.0)
    trajopt.AddPathPositionConstraint(prob.q_goal, prob.q_goal, 1.0)
    trajopt.AddPathVelocityConstraint(zero, zero, 0.0)
    trajopt.AddPathVelocityConstraint(zero, zero, 1.0)
    s = np.linspace(0.0, 1.0, int(n_samples))
    trajopt.AddEffortBoundsAtNormalizedTimes(plant, s, -prob.torque_limit, prob.torque_limit,
                                             context)
    K = np.kron(np.asarray(spline.gram(2)), np.eye(n))        # ∫ Σ q̈² dt = x^T K x
    x = trajopt.control_points().reshape(-1, order="F")      # = P.reshape(-1) in C order
    prog.AddQuadraticCost(2.0 * K, np.zeros(K.shape[0]), x, is_convex=True)
    prog.SetInitialGuess(trajopt.control_points(), initial_control_points(prob).T)
    prog.SetInitialGuess(trajopt.duration(), T)
    sol = _solver(solver)
    if sol is None:
        sol = MakeSolver(ChooseBestSolver(prog))
    if not sol.available() or not sol.enabled():
        raise NotFoundError("Drake solver (available in this build)", solver,
                            [n_ for n_ in SOLVERS if n_ != solver])
    build = time.perf_counter() - t0
    t1 = time.perf_counter()
    result = sol.Solve(prog)
    elapsed = time.perf_counter() - t1
    P = np.asarray(result.GetSolution(trajopt.control_points()), dtype=float).T.copy()
    details = result.get_solver_details()
    status = str(getattr(details, "info", getattr(details, "status", "")))
    name = result.get_solver_id().name()
    return PeerSolution(
        problem=prob.name, tool="drake", method="sampled", solver=name,
        params={"N": int(n_samples)}, P=P, success=bool(result.is_success()),
        status=f"{result.get_solution_result().name} ({status})", build_time=build,
        solve_time=elapsed, iterations=-1, objective=float(result.get_optimal_cost()),
        duration=float(result.GetSolution(trajopt.duration())), sample_times=s * T,
        extra={"drake_version": version()})
