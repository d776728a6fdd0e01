"""Friction cones (Eq. 8): exact Coulomb checks and linearised pyramids.

The Coulomb cone of a contact with friction coefficient μ is
``K = {F = (F_t1, F_t2, F_n) : ‖F_t‖ ≤ μ F_n}`` (which implies ``F_n ≥ 0``),
in the contact's local frame; forces in [N].  Eq. 8 of the paper prints the
no-sliding condition as ``|F_t|² ≤ μ F_n²``; the Coulomb cone squared is
``‖F_t‖² ≤ μ² F_n²`` (see ``paper_results/contact_forces/errata.md``).

Linearised cones ("pyramids") with ``k >= 3`` facets: the *inner* pyramid
is the polygon inscribed in the circle of radius μF_n (a subset of the cone:
sound), the *outer* one is circumscribed (a superset: admits forces that
slide by up to ``1/cos(π/k) − 1`` of μF_n).  Facet ``j`` reads
``cos θ_j F_t1 + sin θ_j F_t2 ≤ c μ F_n`` with ``θ_j = 2π j / k + offset``
and ``c = cos(π/k)`` (inner) or ``1`` (outer).
"""

from __future__ import annotations

import numpy as np

from repro.errors import InputError


def pyramid_facets(facets: int = 4, inner: bool = True, offset: float | None = None
                   ) -> tuple[np.ndarray, float]:
    """Facet normals (k, 2) in the tangent plane and the factor ``c`` (see module doc).

    Args:
        facets: number k >= 3 of facets.
        inner: inscribed (True, conservative) or circumscribed (False) pyramid.
        offset: angle [rad] of the first facet normal; default ``π/k`` for
            ``inner`` (so that with k = 4 the facets are ``|F_t1| ± F_t2 ...``
            with vertices on the tangent axes) and 0 for outer (facets normal to
            the axes: ``|F_t1|, |F_t2| ≤ μ F_n``).
    """
    if not isinstance(facets, int | np.integer) or facets < 3:
        raise InputError(f"facets must be an integer >= 3, got {facets!r}")
    if offset is None:
        offset = np.pi / facets if inner else 0.0
    th = 2 * np.pi * np.arange(facets) / facets + offset
    return np.column_stack([np.cos(th), np.sin(th)]), (np.cos(np.pi / facets) if inner else 1.0)


def pyramid_rows(mu: float, facets: int = 4, inner: bool = True,
                 offset: float | None = None) -> np.ndarray:
    """Rows C (k, 3) with ``C @ F <= 0`` ⇔ F (local, [N]) inside the pyramid."""
    nrm, c = pyramid_facets(facets, inner, offset)
    return np.column_stack([nrm, -c * mu * np.ones(len(nrm))])


def _forces(forces) -> np.ndarray:
    F = np.asarray(forces, dtype=float)
    if F.shape[-1] != 3:
        raise InputError(f"forces must end with an axis of length 3 (t1, t2, n), got {F.shape}")
    if not np.all(np.isfinite(F)):
        raise InputError("forces contain NaN or inf")
    return F


def cone_margin(forces, mu) -> np.ndarray:
    """``μ F_n − ‖F_t‖`` [N] per contact (>= 0 inside the Coulomb cone); shape (...,)."""
    F = _forces(forces)
    return np.asarray(mu) * F[..., 2] - np.hypot(F[..., 0], F[..., 1])


def cone_violation(forces, mu) -> float:
    """Max over contacts of ``(‖F_t‖ − μ F_n)⁺`` [N]: 0 when every force is in its cone."""
    return float(max(0.0, -np.min(cone_margin(forces, mu))))


def unilaterality_violation(forces, fmin: float = 0.0) -> float:
    """Max over contacts of ``(fmin − F_n)⁺`` [N]: 0 when every contact pushes by >= fmin."""
    F = _forces(forces)
    return float(max(0.0, np.max(fmin - F[..., 2])))


def in_cone(forces, mu, tol: float = 0.0) -> np.ndarray:
    """Boolean per contact: ``‖F_t‖ ≤ μ F_n + tol`` (Coulomb, includes F_n >= -tol/μ)."""
    return cone_margin(forces, mu) >= -tol


def in_pyramid(forces, mu, facets: int = 4, inner: bool = True, offset: float | None = None,
               tol: float = 0.0) -> np.ndarray:
    """Boolean per contact: inside the linearised cone (all facets, and ``F_n >= -tol``)."""
    F = _forces(forces)
    nrm, c = pyramid_facets(facets, inner, offset)
    lhs = F[..., :2] @ nrm.T - (c * np.asarray(mu) * F[..., 2])[..., None]
    return (lhs.max(-1) <= tol) & (F[..., 2] >= -tol)


def printed_eq8(forces, mu) -> np.ndarray:
    """Eq. 8 exactly as printed: ``F_n > 0`` and ``|F_t|² ≤ μ F_n²`` (per contact).

    Kept only to document the erratum: with μ < 1 it admits forces outside the
    Coulomb cone (it is the cone of coefficient √μ).
    """
    F = _forces(forces)
    return (F[..., 2] > 0) & (F[..., 0] ** 2 + F[..., 1] ** 2 <= np.asarray(mu) * F[..., 2] ** 2)
