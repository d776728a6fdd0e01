"""The tolerances of the verdict, stated once.

A motion *passes* a family when the largest excess e(t) of that family over the dense
samples (and over [0, T] for its certificate) is at most the family's tolerance, where
e(t) <= 0 means "inside the limit" (units of the family):

============== ====================================== ========= ===================================
family         excess e(t)                            default   why this value
============== ====================================== ========= ===================================
position       max(q − q_max, q_min − q)   [rad]      1e-7      IPOPT relaxes every variable bound
                                                                by ``bound_relax_factor`` = 1e-8
                                                                × max(1, |bound|) (<= 3.2e-8 rad
                                                                for limits within ±π: the position
                                                                limits are bounds on the control
                                                                points); ×3 for the float
                                                                evaluation; 1e-7 rad is 6e-6°,
                                                                far below joint encoder resolution
velocity       |q̇| − q̇_max                [rad/s]    1e-6      the hull rows are linear; IPOPT's
                                                                ``tol`` (1e-6) on rows scaled by
                                                                1/q̇_max <= 1 rad/s: a solved motion
                                                                is within it
torque         |Γ| − Γ_max                 [N·m]      1e-3      rows scaled by 1/Γ_max (Γ_max <=
                                                                ~300 N·m on HRP-2 / Talos):
                                                                IPOPT's ``tol`` 1e-6 of that is
                                                                <= 3e-4 N·m; 1 mN·m is 1e-5 of the
                                                                smallest HRP-2 limit and below any
                                                                actuator's torque resolution, yet
                                                                keeps the paper's between-sample
                                                                escapes (0.05 N·m and more) visible
unilaterality  fmin − F_n                  [N]        1e-3      force rows are scaled by 1/(m g)
                                                                (~560 N): IPOPT's 1e-6 of that is
                                                                ~6e-4 N
friction       |F_t| − μ F_n (exact cone)  [N]        1e-3      as unilaterality
drift          |r| of the minimal contact  [m]        1e-5      the scenario's
               coordinates (position rows;                      ``constraints.drift_tolerance``
               orientation rows × the                           (written into the file) is used;
               contact's half length L)                         this default (the scenario
                                                                default) only for files that do
                                                                not state one
collision      margin − d (sphere pairs)   [m]        1e-6      1 µm: geometry is known to mm
environment    margin − d (obstacles)      [m]        1e-6      as collision
============== ====================================== ========= ===================================

The verification checks each family against ``limit + tolerance`` (its certificate
too: ``proved`` means e(t) <= tolerance for every t).  The drift family's limit is 0
(the contact holds) and its tolerance the stated ε.

:class:`Tolerances` is the object that travels: defaults here, overrides from a scenario
(``Tolerances.from_dict``), written into the trajectory file (``to_dict``), returned in
the verification result for the tables.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

from repro.errors import InputError

__all__ = ["DEFAULTS", "FAMILIES", "UNITS", "Tolerances"]

#: Every verified family, in table order.
FAMILIES = ("position", "velocity", "torque", "unilaterality", "friction", "drift",
            "collision", "environment")

#: Unit of each family's excess (and tolerance).
UNITS = {"position": "rad", "velocity": "rad/s", "torque": "N·m", "unilaterality": "N",
         "friction": "N", "drift": "m", "collision": "m", "environment": "m"}


@dataclass(frozen=True)
class Tolerances:
    """Tolerance of each family, in the units of :data:`UNITS` (module docstring)."""

    position: float = 1e-7
    velocity: float = 1e-6
    torque: float = 1e-3
    unilaterality: float = 1e-3
    friction: float = 1e-3
    drift: float = 1e-5
    collision: float = 1e-6
    environment: float = 1e-6

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise InputError(f"tolerances.{f.name}: expected a number, got {v!r}")
            if not (v >= 0.0 and v < float("inf")):
                raise InputError(f"tolerances.{f.name}: must be finite and >= 0, got {v!r}")
            object.__setattr__(self, f.name, float(v))

    @classmethod
    def from_dict(cls, d: dict[str, Any] | None, where: str = "tolerances") -> Tolerances:
        """Defaults overridden by ``d`` (unknown key: :class:`InputError` naming it)."""
        if d is None:
            return cls()
        if not isinstance(d, dict):
            raise InputError(f"{where}: expected a table of family -> tolerance")
        unknown = sorted(set(d) - set(FAMILIES))
        if unknown:
            raise InputError(f"{where}.{unknown[0]}: unknown family (families: "
                             f"{', '.join(FAMILIES)})")
        try:
            return cls(**{k: d[k] for k in d})
        except InputError as exc:
            raise InputError(str(exc).replace("tolerances.", f"{where}.", 1)) from None

    def replace(self, **changes: float) -> Tolerances:
        """A copy with some families changed."""
        return Tolerances.from_dict({**self.to_dict(), **changes})

    def to_dict(self) -> dict[str, float]:
        """Family -> tolerance (for the file and the tables)."""
        return asdict(self)

    def __getitem__(self, family: str) -> float:
        if family not in FAMILIES:
            raise InputError(f"family: unknown {family!r} (families: {', '.join(FAMILIES)})")
        return float(getattr(self, family))


#: The defaults (module docstring).
DEFAULTS = Tolerances()
