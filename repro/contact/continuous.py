"""Eq. 8 over an interval: sound certificates of friction and unilaterality.

A contact force that is a polynomial of local time τ [s] on an interval,
``F(τ) = Σ_k a_k τ^k`` (local frame (t1, t2, n), [N]), stays in its Coulomb
cone for every τ of the interval if

* **vector convex hull**: every Bernstein control point of the vector F lies
  in the cone (the curve lies in the convex hull of its control points and
  the cone is convex).  With the exact cone this reads ``‖b_t‖ ≤ μ b_n``;
  with an *inner* pyramid the conditions are linear in the control points
  (and so in the power coefficients).  An *outer* pyramid is not sound for
  the exact cone: it only certifies the outer pyramid.
* **scalar form**: the Bernstein coefficients of the exact polynomial
  ``g(τ) = μ² F_n(τ)² − ‖F_t(τ)‖²`` (degree 2d, computed by full products,
  never by truncated jets) are >= 0 *and* those of ``F_n(τ) − fmin`` are >= 0.
  ``g >= 0`` alone is a double cone that admits pulling forces.

Both imply ``‖F_t(τ)‖ ≤ μ F_n(τ)`` and ``F_n(τ) >= fmin`` on the whole
interval (soundness); neither is exact (tightness improves with
``subdivisions`` and ``elevate``).  Input arrays have the degree on the LAST
axis and the force components (t1, t2, n) on the one before, i.e. shape
``(..., 3, d + 1)`` (the convention of :mod:`repro.bounds.bernstein`); a
:class:`repro.scalars.taylor.Jet` of forces (coefficients ``(d + 1, ..., 3)``) is
accepted too.  Margins are returned so that ``>= 0`` means satisfied; they
work on numpy object arrays (CasADi ``SX``) for the optimiser, except where
noted.
"""

from __future__ import annotations

import numpy as np
import scipy.optimize

from repro.bounds.bernstein import elevate_degree, from_jet, power_to_bernstein, subdivide
from repro.contact.cones import pyramid_facets
from repro.errors import InputError
from repro.scalars.polynomials import poly_mul


def force_coefficients(F) -> np.ndarray:
    """Power coefficients with shape (..., 3, d + 1) from an array or a force Jet."""
    if hasattr(F, "coefficients"):
        F = from_jet(F)
    a = F if isinstance(F, np.ndarray) and F.dtype == object else np.asarray(F, dtype=float)
    if a.ndim < 2 or a.shape[-2] != 3:
        raise InputError(f"force coefficients must have shape (..., 3, d + 1) "
                         f"(components t1, t2, n; degree last), got {a.shape}")
    if a.dtype != object and not np.all(np.isfinite(a)):
        raise InputError("force coefficients contain NaN or inf")
    return a


def _mu(mu, batch: tuple[int, ...]):
    m = np.asarray(mu, dtype=float)
    if not np.all(np.isfinite(m)) or np.any(m < 0):
        raise InputError(f"mu must be finite and >= 0, got {mu!r}")
    try:
        return np.broadcast_to(m, batch)
    except ValueError:
        raise InputError(f"mu of shape {m.shape} does not broadcast to {batch}") from None


def bernstein_forces(F, dt=None, *, interval=None, subdivisions: int = 1,
                     elevate: int = 0) -> np.ndarray:
    """Bernstein control points of F on the interval, shape (..., 3, m + 1) [N].

    With ``subdivisions = k > 1`` the shape is (k, ..., 3, m + 1) (sub-interval first).
    """
    a = force_coefficients(F)
    p = elevate_degree(power_to_bernstein(a, dt, interval=interval), elevate)
    return subdivide(p, subdivisions) if subdivisions > 1 else p


def hull_margins(F, mu, dt=None, *, interval=None, cone: str = "exact", facets: int = 4,
                 inner: bool = True, fmin: float = 0.0, squared: bool = False,
                 subdivisions: int = 1, elevate: int = 0):
    """Vector-hull margins of every Bernstein control point; all >= 0 certifies the interval.

    Args:
        F: force power coefficients (..., 3, d + 1) or a Jet.
        mu: friction coefficient(s), broadcast to ``F.shape[:-2]``.
        dt: length of the local-time interval [0, dt] [s] (see
            :func:`repro.bounds.bernstein.power_to_bernstein`).
        interval: or the local-time interval (lo, hi) [s] itself.
        cone: ``"exact"`` (Coulomb) or ``"pyramid"``.
        facets: number of facets of the pyramid.
        inner: inner pyramid (``inner=False`` is NOT sound for the exact cone).
        fmin: lower bound on F_n [N].
        squared: exact cone as ``μ² b_n² − ‖b_t‖²`` (smooth; needed for object arrays).
        subdivisions: de Casteljau pieces per interval (tightening; numeric input only).
        elevate: degree elevation (tightening; numeric input only).

    Returns:
        (cone_margins, normal_margins): cone margins of shape (..., m + 1) for the exact
        cone or (..., facets, m + 1) for a pyramid [N, or N² when squared]; normal
        margins ``b_n − fmin`` of shape (..., m + 1) [N].
    """
    p = bernstein_forces(F, dt, interval=interval, subdivisions=subdivisions, elevate=elevate)
    batch = p.shape[:-2]
    m = _mu(mu, batch)[..., None]
    bt1, bt2, bn = p[..., 0, :], p[..., 1, :], p[..., 2, :]
    if cone == "exact":
        if squared:
            cm = (m * m) * (bn * bn) - (bt1 * bt1 + bt2 * bt2)
        else:
            if p.dtype == object:
                raise InputError("the non-squared exact cone needs numeric coefficients; "
                                 "use squared=True with symbolic ones")
            cm = m * bn - np.hypot(bt1, bt2)
    elif cone == "pyramid":
        nrm, c = pyramid_facets(facets, inner)
        cm = np.stack([(c * m) * bn - (nrm[j, 0] * bt1 + nrm[j, 1] * bt2)
                       for j in range(len(nrm))], axis=-2)
    else:
        raise InputError(f"cone must be 'exact' or 'pyramid', got {cone!r}")
    return cm, bn - fmin


def certify_hull(F, mu, dt=None, *, interval=None, cone: str = "exact", facets: int = 4,
                 inner: bool = True, fmin: float = 0.0, subdivisions: int = 1,
                 elevate: int = 0) -> np.ndarray:
    """True where the vector hull certifies ``F(τ) ∈ cone`` and ``F_n(τ) >= fmin`` for all τ.

    Returns a boolean array of shape ``F.shape[:-2]`` (per contact and interval).
    Sound for ``cone="exact"`` and for inner pyramids (``inner=False`` certifies the
    outer pyramid only).
    """
    cm, nm = hull_margins(F, mu, dt, interval=interval, cone=cone, facets=facets, inner=inner,
                          fmin=fmin, subdivisions=subdivisions, elevate=elevate)
    if cone == "pyramid":
        cm = cm.min(axis=-2)
    ok = (cm.min(axis=-1) >= 0) & (nm.min(axis=-1) >= 0)
    return ok.all(axis=0) if subdivisions > 1 else ok


def friction_polynomial(F, mu) -> np.ndarray:
    """Power coefficients (..., 2d + 1) of ``g(τ) = μ² F_n² − F_t1² − F_t2²`` [N²], exact.

    Full-degree products (:func:`repro.scalars.polynomials.poly_mul`): no truncation.
    """
    a = force_coefficients(F)
    m = _mu(mu, a.shape[:-2])[..., None]
    t1, t2, fn = a[..., 0, :], a[..., 1, :], a[..., 2, :]
    return (m * m) * poly_mul(fn, fn, axis=-1) - poly_mul(t1, t1, axis=-1) \
        - poly_mul(t2, t2, axis=-1)


def scalar_margins(F, mu, dt=None, *, interval=None, fmin: float = 0.0,
                   subdivisions: int = 1, elevate: int = 0):
    """Scalar-form margins of Eq. 8; all >= 0 certifies it on the interval.

    The Bernstein coefficients of ``g = μ² F_n² − ‖F_t‖²`` (..., 2d + 1) [N²]
    and of ``F_n − fmin`` (..., d + 1) [N].
    """
    a = force_coefficients(F)
    g = elevate_degree(power_to_bernstein(friction_polynomial(a, mu), dt, interval=interval),
                       elevate)
    fn = elevate_degree(power_to_bernstein(a[..., 2, :], dt, interval=interval), elevate)
    fn = fn - fmin
    if subdivisions > 1:
        g, fn = subdivide(g, subdivisions), subdivide(fn, subdivisions)
    return g, fn


def certify_scalar(F, mu, dt=None, *, interval=None, fmin: float = 0.0,
                   subdivisions: int = 1, elevate: int = 0) -> np.ndarray:
    """True where the scalar form (g >= 0 AND F_n >= fmin, Bernstein) certifies the interval."""
    g, fn = scalar_margins(F, mu, dt, interval=interval, fmin=fmin,
                           subdivisions=subdivisions, elevate=elevate)
    ok = (g.min(axis=-1) >= 0) & (fn.min(axis=-1) >= 0)
    return ok.all(axis=0) if subdivisions > 1 else ok


def sampled_margin(F, mu, dt=None, *, interval=None, samples: int = 2001,
                   refine: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Ground truth by dense sampling (+ bounded local refinement of the worst sample).

    Returns:
        (min over τ of ``μ F_n − ‖F_t‖`` [N], min over τ of ``F_n`` [N]), each of shape
        ``F.shape[:-2]``.  Sampling can only over-estimate a minimum; the refinement
        (``scipy.optimize.minimize_scalar`` on the bracket of the worst sample)
        brings it to the true local minimum to ~1e-12 relative.
    """
    a = force_coefficients(F)
    if a.dtype == object:
        raise InputError("sampled_margin needs numeric coefficients")
    if interval is None:
        if dt is None:
            raise InputError("give dt or interval")
        interval = (0.0, float(dt))
    lo, hi = map(float, interval)
    tau = np.linspace(lo, hi, samples)
    d = a.shape[-1] - 1
    V = tau[:, None] ** np.arange(d + 1)                              # (S, d + 1)
    vals = np.einsum("...ck,sk->...cs", a, V)                         # (..., 3, S)
    m = _mu(mu, a.shape[:-2])
    marg = m[..., None] * vals[..., 2, :] - np.hypot(vals[..., 0, :], vals[..., 1, :])
    cm, nm = marg.min(-1), vals[..., 2, :].min(-1)
    if refine:
        flat_a = a.reshape(-1, 3, d + 1)
        flat_m = m.reshape(-1)
        idx_c, idx_n = marg.reshape(len(flat_a), -1).argmin(-1), \
            vals[..., 2, :].reshape(len(flat_a), -1).argmin(-1)
        cm, nm = cm.reshape(-1).copy(), nm.reshape(-1).copy()
        step = (hi - lo) / (samples - 1)
        for i in range(len(flat_a)):
            ai, mi = flat_a[i], flat_m[i]

            def fc(t, ai=ai, mi=mi):
                v = ai @ (t ** np.arange(d + 1))
                return mi * v[2] - np.hypot(v[0], v[1])

            def fn(t, ai=ai):
                return ai[2] @ (t ** np.arange(d + 1))
            for f, k, out in ((fc, idx_c[i], cm), (fn, idx_n[i], nm)):
                t0 = tau[k]
                b = (max(lo, t0 - step), min(hi, t0 + step))
                if b[1] > b[0]:
                    r = scipy.optimize.minimize_scalar(f, bounds=b, method="bounded",
                                                       options={"xatol": 1e-14 * (hi - lo)})
                    out[i] = min(out[i], float(r.fun))
        cm, nm = cm.reshape(a.shape[:-2]), nm.reshape(a.shape[:-2])
    return cm, nm
