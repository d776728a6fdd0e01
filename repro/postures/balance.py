"""Static balance of a stance: support polygon, friction-cone LP, the paper's closed form.

* :func:`support_polygon`: the convex hull of the supporting points (x, y) with its
  unit outward edge normals (2D: the support interval along x);
* :func:`balance_lp`: the largest margin s such that forces inside inner friction
  pyramids (hence inside the exact Coulomb cones) balance the weight (HiGHS LP);
* :func:`closed_form_map` / :func:`closed_form`: the paper's closed-form static forces
  (Eq. 9, β = α = 1) through :mod:`repro.contact`, and their cone violation.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, QhullError

from repro.errors import InputError, SolverError
from repro.scalars.linalg import skew
from repro.units import GRAVITY

G = GRAVITY  # [m/s²] (repro.units)
DEFAULT_MU = 0.3         # friction coefficient when the robot states none [-]
FMIN = 1e-3              # [N] minimum normal force (public HRP-2 setup, pinocchio_inv_dyn)


def frame_from_normal(n: np.ndarray) -> np.ndarray:
    """Rotation with columns (t1, t2, n)."""
    n = n / np.linalg.norm(n)
    a = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    t1 = np.cross(a, n)
    t1 /= np.linalg.norm(t1)
    return np.column_stack([t1, np.cross(n, t1), n])


def support_polygon(points: np.ndarray, planar: bool):
    """(vertices, A, b) with A the unit outward edge normals: inside <=> A c <= b."""
    if planar:
        xmin, xmax = points[:, 0].min(), points[:, 0].max()
        if xmax - xmin < 1e-9:
            raise InputError("targets: support interval has zero length")
        A = np.array([[1.0, 0.0], [-1.0, 0.0]])
        b = np.array([xmax, -xmin])
        return np.array([[xmin, 0.0], [xmax, 0.0]]), A, b
    xy = points[:, :2]
    try:
        hull = ConvexHull(xy)
    except QhullError:
        raise InputError(f"targets: the {len(xy)} supporting points span no area (aligned or "
                         f"coincident); no support polygon") from None
    eq = hull.equations  # a x + b y + c <= 0 inside, (a, b) unit
    return xy[hull.vertices], eq[:, :2], -eq[:, 2]


def balance_lp(points: np.ndarray, normals: np.ndarray, com: np.ndarray, mass: float,
               mu: float, planar: bool = False) -> tuple[float, np.ndarray]:
    """Largest s such that forces inside inner friction pyramids balance the weight.

    Variables: one world force per point (3D) or (f_x, f_z) per point (2D).
    Constraints: Σ f_i = m g ẑ, Σ p_i × f_i = c × m g ẑ; per point
    n·f >= s and (μ/√2) n·f ± t_k·f >= s (4-facet inner pyramid: inside it
    means inside the exact Coulomb cone); s <= m g.

    Args:
        points: (k, 3) contact points [m].
        normals: (k, 3) unit surface normals.
        com: (3,) centre of mass [m].
        mass: [kg].
        mu: friction coefficient [-].
        planar: sagittal problem (forces and moments in the x-z plane).

    Returns:
        (s [N], forces (k, 3) [N] world).  s <= 0: not strictly balanceable.

    Raises:
        SolverError: the LP solver fails (not for infeasibility: s is returned).
    """
    k = len(points)
    dims = [0, 2] if planar else [0, 1, 2]
    nd = len(dims)
    nvar = k * nd + 1
    W = mass * G
    Aeq, beq = [], []
    for ax in dims:  # force balance
        row = np.zeros(nvar)
        row[[i * nd + dims.index(ax) for i in range(k)]] = 1.0
        Aeq.append(row)
        beq.append(W if ax == 2 else 0.0)
    moment_axes = [1] if planar else [0, 1, 2]
    m_w = np.cross(com, [0.0, 0.0, W])
    for ax in moment_axes:
        row = np.zeros(nvar)
        for i, p in enumerate(points):
            S = skew(p)[ax]  # (p × f)_ax = S · f
            row[i * nd:(i + 1) * nd] = S[dims]
        Aeq.append(row)
        beq.append(m_w[ax])
    Aub, bub = [], []
    c = mu / np.sqrt(2.0) if not planar else mu
    for i, n in enumerate(normals):
        R = frame_from_normal(np.asarray(n, float))
        n_ = R[:, 2][dims]
        tangents = [R[:, 0], R[:, 1]] if not planar else [np.cross([0.0, 1.0, 0.0], R[:, 2])]
        rows = [n_] + [c * n_ + sgn * t[dims] for t in tangents for sgn in (1.0, -1.0)]
        for r in rows:  # -(r·f) + s <= 0
            a = np.zeros(nvar)
            a[i * nd:(i + 1) * nd] = -r
            a[-1] = 1.0
            Aub.append(a)
            bub.append(0.0)
    cost = np.zeros(nvar)
    cost[-1] = -1.0
    bounds = [(None, None)] * (nvar - 1) + [(None, W)]
    res = linprog(cost, A_ub=np.array(Aub), b_ub=np.array(bub), A_eq=np.array(Aeq),
                  b_eq=np.array(beq), bounds=bounds, method="highs")
    if res.status == 2:  # infeasible even with s free: cannot happen (s -> -inf) but be safe
        return -np.inf, np.zeros((k, 3))
    if res.status != 0:
        raise SolverError("balance LP failed", status=res.message)
    f = np.zeros((k, 3))
    f[:, dims] = res.x[:-1].reshape(k, nd)
    return float(res.x[-1]), f


def contact_api():
    """repro.contact's closed form, or None if that package is not installed."""
    try:
        from repro import contact
        from repro.contact import planar
    except ImportError:
        return None
    return contact, planar


def closed_form_map(points, normals, mu, planar: bool) -> np.ndarray:
    """The paper's linear map from the base wrench D2 to the stacked contact forces."""
    api = contact_api()
    if api is None:
        raise InputError("closed_form_cones: repro.contact is not available")
    contact, pl = api
    if planar:
        cs = [pl.Contact2D(position=p[[0, 2]], rotation=frame_2d(n), mu=mu)
              for p, n in zip(points, normals, strict=True)]
        return pl.closed_form_map_2d(cs)
    cs = [contact.Contact(position=np.asarray(p, float),
                          rotation=contact.frame_from_normal(n), mu=mu)
          for p, n in zip(points, normals, strict=True)]
    return contact.closed_form_map(cs)


def frame_2d(n: np.ndarray) -> np.ndarray:
    """Planar frame (columns t, n) in (x, z) coordinates for a world normal n."""
    nn = np.array([n[0], n[2]], dtype=float)
    nn /= np.linalg.norm(nn)
    t = np.array([nn[1], -nn[0]])  # t = n rotated by -90°: for n = +z, t = +x
    return np.column_stack([t, nn])


def closed_form(points, normals, com, mass, mu, planar: bool):
    """Paper's closed-form static forces (β = α = 1) and their cone violation [N].

    Returns ``(forces (k, 3) local (t1, t2, n) — 2D: (t, 0, n) —, violation)``
    or ``(None, None)`` without ``repro.contact``.
    """
    if contact_api() is None:
        return None, None
    W = mass * G
    K = closed_form_map(points, normals, mu, planar)
    if planar:
        F2 = (K @ np.array([W * com[0], 0.0, -W])).reshape(-1, 2)
        F = np.column_stack([F2[:, 0], np.zeros(len(F2)), F2[:, 1]])
    else:
        d2 = np.concatenate([np.cross(com, [0.0, 0.0, -W]), [0.0, 0.0, -W]])
        F = (K @ d2).reshape(-1, 3)
    viol = np.maximum(np.linalg.norm(F[:, :2], axis=1) - mu * F[:, 2], 0.0)
    viol = np.maximum(viol, -F[:, 2])
    return F, float(viol.max())


