"""The result of one solve of a :class:`~repro.peers.problems.PeerProblem`, any tool."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["PeerSolution"]


@dataclass
class PeerSolution:
    """One solve by one tool.

    Attributes:
        problem: problem name.
        tool: ``"drake"`` or ``"repro"``.
        method: how torques were constrained (``"sampled"``, ``"taylor"``,
            ``"taylor_model"``).
        solver: the NLP solver that ran (e.g. ``"SNOPT"``, ``"IPOPT"``).
        params: parameters of the method (sample count, order, intervals, ...).
        P: control points (n_ctrl, n_joints) [rad] of the solution (the last
            iterate when the solve failed).
        success: the solver reported success (for ``taylor_model``: every round
            solved and the final certificate proves the torque limits).
        status: the solver's status string.
        build_time: time to build the optimisation problem [s].
        solve_time: time spent in the solver(s) [s] (``taylor_model``: all rounds,
            margins and the in-loop certificates included).
        iterations: solver iterations (sum over rounds; -1 if unknown).
        objective: objective value reported by the tool [rad²/s³].
        duration: the trajectory duration [s].
        sample_times: the times [s] where the tool constrained the torques
            (Drake), else None.
        extra: anything else (round table of the margin loop, ...).
    """

    problem: str
    tool: str
    method: str
    solver: str
    params: dict[str, Any]
    P: np.ndarray
    success: bool
    status: str
    build_time: float
    solve_time: float
    iterations: int
    objective: float
    duration: float
    sample_times: np.ndarray | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """Short label, e.g. ``drake sampled N=16 (SNOPT)``."""
        p = ", ".join(f"{k}={v}" for k, v in self.params.items())
        return f"{self.tool} {self.method} {p} ({self.solver})"
