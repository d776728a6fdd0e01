"""The result of a verification: one verdict and one table of families.

The result of a verification: one verdict, one table of families, the numbers the
tables and the CLI need.

A motion **passes** when its solve succeeded (or none is recorded,
:mod:`repro.verification.provenance`), its model and limits are the ones it was planned
with, and every family is within its tolerance on the dense samples with a certificate
that is not ``violated``.  ``verdict`` is ``"pass"`` or ``"fail: torque, drift"`` (the
failing families and checks, in table order); ``proved`` says in addition whether every
certificate is ``proved`` (a guarantee for every t, not only "not violated").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from repro.verification.families import FamilyResult
from repro.verification.provenance import Check

__all__ = ["Verification"]


@dataclass
class Verification:
    """Verified numbers of a motion.

    Legacy attributes (kept for the tables and studies that read them):
        max_violation: family -> max violation over the dense samples beyond the exact
            limit (0 = satisfied) [N·m, rad, rad/s, N, N]; ``drift`` is the largest
            distance of an active contact point from its target [m]; ``collision`` the
            deepest sphere-pair penetration [m] (robots with pairs).
        margins: family -> the signed worst value (negative = inside the limits).
        peak_torque_ratio: (n_act,) max |Γ_j| / Γ_max,j.
        certificate: the torque family's :func:`repro.bounds.certify` table (or None);
            certificate_summary: its summary.
        socp: balance-check counts (samples, feasible, infeasible, failed).
        cop_margin: flat contact key -> min CoP margin [m] (negative: outside).
        samples: the dense :class:`repro.verification.sampler.Samples`; times: seconds
            per part; socp_samples / socp_forces: the SOCP-checked samples and forces.

    Verdict attributes:
        families: family -> :class:`repro.verification.families.FamilyResult` (table
            order); tolerances: the :class:`repro.trajectory.tolerances.Tolerances` used;
        checks: the provenance :class:`~repro.verification.provenance.Check` rows (solve,
            model, limits); forces_mode: the forces verified (``closed_form``,
            ``qp_forces``); diagnostics: the centroidal cross-check [N, N·m] and notes.
    """

    max_violation: dict[str, float]
    margins: dict[str, float]
    peak_torque_ratio: np.ndarray
    certificate: pd.DataFrame | None
    certificate_summary: dict[str, Any]
    socp: dict[str, int]
    cop_margin: dict[str, float]
    samples: Any
    times: dict[str, float] = field(default_factory=dict)
    socp_samples: np.ndarray | None = None
    socp_forces: np.ndarray | None = None
    families: dict[str, FamilyResult] = field(default_factory=dict)
    tolerances: Any = None
    checks: list[Check] = field(default_factory=list)
    forces_mode: str = "closed_form"
    diagnostics: dict[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------------ the verdict
    @property
    def failing(self) -> list[str]:
        """Failing checks and families, in table order."""
        return [c.name for c in self.checks if not c.passed] + \
            [k for k, f in self.families.items() if not f.passed]

    @property
    def passed(self) -> bool:
        """True iff the motion passes (module docstring)."""
        return not self.failing

    @property
    def verdict(self) -> str:
        """``"pass"`` or ``"fail: family, family"``."""
        return "pass" if self.passed else "fail: " + ", ".join(self.failing)

    @property
    def proved(self) -> bool:
        """Every family's certificate is ``proved`` (and the motion passes)."""
        return self.passed and all(f.certificate.status == "proved"
                                   for f in self.families.values())

    @property
    def solve_status(self) -> str:
        """``optimal`` / ``acceptable`` / ``success`` / ``failed`` / ``not recorded``."""
        return next((c.status for c in self.checks if c.name == "solve"), "not recorded")

    # ------------------------------------------------------------------ tables
    def table(self) -> pd.DataFrame:
        """One row per family (the table of the verdict).

        One row per family: verdict, dense max excess (time, where), tolerance,
        certificate (violated at t with value), certified margin, times.
        """
        return pd.DataFrame([f.to_dict() for f in self.families.values()])

    def columns(self) -> dict[str, Any]:
        """Flat columns for the results tables.

        Flat columns for the results tables: ``verdict``, ``solve_status``,
        ``proved``, and per family ``<family>_verdict``, ``<family>_excess``,
        ``<family>_tolerance``, ``<family>_certificate``, ``<family>_margin``.
        """
        out: dict[str, Any] = {"verdict": self.verdict, "solve_status": self.solve_status,
                               "proved": self.proved, "forces_verified": self.forces_mode}
        for k, f in self.families.items():
            out[f"{k}_verdict"] = "pass" if f.passed else "fail"
            out[f"{k}_excess"] = float(f.dense_max)
            out[f"{k}_tolerance"] = float(f.tolerance)
            out[f"{k}_certificate"] = f.certificate.status
            out[f"{k}_margin"] = float(f.certificate.margin)
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain numbers for run.json, the tables and the CLI.

        Plain numbers (for run.json, tables and the CLI): today's keys plus
        ``verdict``, ``passed``, ``proved``, ``solve``, ``checks``, ``families``,
        ``tolerances``, ``forces_verified``, ``diagnostics``.
        """
        out: dict[str, Any] = {f"max_violation_{k}": float(v)
                               for k, v in self.max_violation.items()}
        out["max_drift_m"] = float(self.margins.get("drift", float("nan")))
        out["peak_torque_ratio"] = [float(x) for x in self.peak_torque_ratio]
        out["certificate"] = self.certificate_summary.get("status", "not run")
        out["certificate_counts"] = {k: self.certificate_summary.get(k)
                                     for k in ("proved", "violated", "undecided")}
        out["certificate_min_margin"] = self.certificate_summary.get("min_margin")
        out["certificate_max_excess"] = self.certificate_summary.get("max_excess")
        out["socp"] = dict(self.socp)
        out["cop_margin_m"] = {k: float(v) for k, v in self.cop_margin.items()}
        out["n_samples"] = int(self.samples.t.size)
        out["times_s"] = {k: float(v) for k, v in self.times.items()}
        out["verdict"] = self.verdict
        out["passed"] = self.passed
        out["proved"] = self.proved
        out["solve_status"] = self.solve_status
        out["checks"] = [c.to_dict() for c in self.checks]
        out["families"] = {k: f.to_dict() for k, f in self.families.items()}
        out["tolerances"] = self.tolerances.to_dict() if self.tolerances is not None else {}
        out["forces_verified"] = self.forces_mode
        out["diagnostics"] = dict(self.diagnostics)
        return out

    # ------------------------------------------------------------------ text
    def format(self) -> str:
        """The human-readable report: the verdict, the checks, the family table."""
        lines = [f"verdict: {self.verdict}" + ("" if not self.passed or self.proved else
                                                "  (not every certificate is proved)")]
        for c in self.checks:
            lines.append(f"  {c.name:<8} {c.status:<13} {c.detail}")
        lines.append(f"  forces   {self.forces_mode}")
        hdr = (f"  {'family':<14}{'verdict':<8}{'dense max excess':>18}  {'tolerance':>9}  "
               f"{'certificate':<12}{'margin':>11}  where / time")
        lines += ["", hdr, "  " + "-" * (len(hdr) - 2)]
        for k, f in self.families.items():
            c = f.certificate
            where = f"{f.dense_where} @ {f.dense_time:.3f} s" if np.isfinite(f.dense_max) \
                else ""
            lines.append(f"  {k:<14}{'pass' if f.passed else 'FAIL':<8}"
                         f"{f.dense_max:>14.3g} {f.unit:<4}{f.tolerance:>9.2g}  "
                         f"{c.status:<12}{c.margin:>11.3g}  {where}")
            if c.status == "violated":
                lines.append(f"  {'':<22}certificate {c.text(f.unit)}")
        lines.append("  (excess: beyond the limit, max over the dense samples; margin: the "
                     "certified worst margin to limit + tolerance, >= 0 when proved)")
        diag = []
        if self.socp.get("samples"):
            diag.append(f"SOCP balance (exact cones, any forces): {self.socp['infeasible']} "
                        f"infeasible of {self.socp['samples']} samples")
        if self.cop_margin:
            k = min(self.cop_margin, key=self.cop_margin.get)
            diag.append(f"min CoP margin {self.cop_margin[k]:.3g} m ({k})")
        if "centroidal_crosscheck_force_N" in self.diagnostics:
            diag.append("D2 base rows vs centroidal: "
                        f"{self.diagnostics['centroidal_crosscheck_force_N']:.1e} N, "
                        f"{self.diagnostics['centroidal_crosscheck_moment_Nm']:.1e} N·m")
        if diag:
            lines += ["", "diagnostics: " + "; ".join(diag)]
        if self.failing:
            lines += ["", "failing:"]
            for c in self.checks:
                if not c.passed:
                    lines.append(f"  {c.name}: {c.status} ({c.detail})")
            for k, f in self.families.items():
                if not f.passed:
                    lines.append(f"  {k}: {f.reason}")
        return "\n".join(lines)
