"""The paper's closed-form contact forces (Eqs. 9-15), scalar, batched, as a map.

Eq. 9 picks the forces ``F_i`` (local frames, [N]) that minimise
``1/2 Σ_i β_i (α_i ‖F_i^t‖² + (F_i^n)²)`` subject to the Newton-Euler
equality ``Σ_i G_i F_i + D2 = 0`` with ``G_i = [P̂_i A_i; A_i]``.  Writing
``W_i = diag(β_i α_i, β_i α_i, β_i)`` and the Lagrangian
``L = 1/2 Σ F_iᵀ W_i F_i + λᵀ (Σ G_i F_i + D2)``, stationarity gives
``F_i = -W_i⁻¹ G_iᵀ λ`` and the constraint ``Ω λ = D2`` with
``Ω = Σ_i G_i W_i⁻¹ G_iᵀ`` (6×6, symmetric positive definite whenever the
stance has three non-collinear contact points).  Hence

    F_i = -W_i⁻¹ G_iᵀ Ω⁻¹ D2,

computed here by a Cholesky factorisation of Ω (never an explicit inverse).
See ``paper_results/contact_forces/errata.md`` for how this differs from the
printed Eqs. 10-15 (sign of Eqs. 13-15, missing transposes in Eq. 12).

Numerics: the minimiser does not depend on the point about which moments are
taken, so Ω is assembled with moments about the centroid of the contact
points (D2 is transported there), which keeps it well conditioned wherever
the world origin is.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg

from repro.contact.contact import Contact, check_wrench, skew, stance_arrays
from repro.errors import DegenerateContactError, InputError

#: A Cholesky pivot smaller than this fraction of its diagonal entry of Ω
#: (a scale-invariant test) means Ω is numerically singular.
PIVOT_TOL = 1e-11


def _degeneracy_reason(positions: np.ndarray) -> str:
    """Why a stance with these contact points (n, 3) [m] has a singular Ω."""
    p = positions - positions.mean(0)
    sv = np.linalg.svd(p, compute_uv=False) if len(p) > 1 else np.zeros(1)
    scale = max(np.abs(positions).max(), 1.0)
    rank = int(np.sum(sv > 1e-9 * scale))
    if rank == 0:
        return ("a single contact point (all contacts coincide): point forces cannot produce "
                "a moment about that point, so Ω (6×6) has rank 3")
    if rank == 1:
        return ("all contact points lie on one line: no force applied on that line has a "
                "moment about it, so Ω (6×6) is singular (rank 5)")
    return "Ω is numerically singular for these contact points, normals and weights"


def _transport(centre: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """Wrench (6,) with moments moved from the world origin to ``centre`` (3,) [m]."""
    cx, cy, cz = centre
    fx, fy, fz = wrench[3:]
    out = np.array(wrench, dtype=float, copy=True)
    out[0] -= cy * fz - cz * fy
    out[1] -= cz * fx - cx * fz
    out[2] -= cx * fy - cy * fx
    return out


def omega(contacts: Sequence[Contact], about: np.ndarray | None = None) -> np.ndarray:
    """Ω = Σ_i G_i W_i⁻¹ G_iᵀ (6, 6) of Eq. 14, moments about ``about`` (default: world origin).

    Units: the moment block is in [m²/weight], the force block in [1/weight].
    """
    pos, rot, _, w = stance_arrays(contacts)
    if about is not None:
        pos = pos - np.asarray(about, dtype=float)
    G = np.concatenate([skew(pos) @ rot, rot], axis=1)      # (n, 6, 3)
    return np.einsum("nak,nk,nbk->ab", G, 1.0 / w, G)


def _grasp_blocks(pc: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Flattened grasp matrix (6, 3n) of points ``pc`` (n, 3) [m] and frames ``rot``."""
    n = len(pc)
    S = np.zeros((n, 3, 3))
    S[:, 0, 1], S[:, 0, 2] = -pc[:, 2], pc[:, 1]
    S[:, 1, 0], S[:, 1, 2] = pc[:, 2], -pc[:, 0]
    S[:, 2, 0], S[:, 2, 1] = -pc[:, 1], pc[:, 0]
    G = np.empty((6, n, 3))
    G[:3] = (S @ rot).transpose(1, 0, 2)
    G[3:] = rot.transpose(1, 0, 2)
    return G.reshape(6, 3 * n)


def _factor(om: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor of Ω (LAPACK dpotrf); DegenerateContactError if singular."""
    d = np.diag(om).copy()
    L, info = scipy.linalg.lapack.dpotrf(om, lower=1, clean=0)
    if info != 0:
        raise DegenerateContactError(_degeneracy_reason(positions))
    piv = np.diag(L) ** 2
    if np.any(piv <= PIVOT_TOL * np.maximum(d, np.finfo(float).tiny)):
        raise DegenerateContactError(_degeneracy_reason(positions))
    return L


def _cho_solve(L: np.ndarray, b: np.ndarray) -> np.ndarray:
    x, info = scipy.linalg.lapack.dpotrs(L, b, lower=1)
    if info != 0:   # pragma: no cover - dpotrs only fails on bad arguments
        raise DegenerateContactError(f"Cholesky solve failed (LAPACK info {info})")
    return x


def closed_form(contacts: Sequence[Contact], wrench) -> np.ndarray:
    """Closed-form minimiser of Eq. 9: forces (n, 3) [N] in each contact's frame (t1, t2, n).

    Args:
        contacts: the stance (at least three non-collinear points).
        wrench: D2 = [Mx, My, Mz, Fx, Fy, Fz] ([N·m], [N]), world frame, moments about
            the world origin.

    Returns:
        Local forces with ``Σ_i [P̂_i A_i; A_i] F_i + D2 = 0``.  Nothing in Eq. 9
        enforces ``F_n >= 0`` or the friction cone: check them (``repro.contact.cones``).

    Raises:
        DegenerateContactError: Ω singular (single point, collinear points).
        InputError: wrench not a finite (6,) array.
    """
    pos, rot, _, w = stance_arrays(contacts)
    d2 = check_wrench(wrench)
    c = pos.mean(0)
    G = _grasp_blocks(pos - c, rot)                       # (6, 3n)
    winv = 1.0 / w.ravel()
    om = (G * winv) @ G.T
    lam = _cho_solve(_factor(om, pos), _transport(c, d2))
    return (-(winv * (lam @ G))).reshape(-1, 3)


def closed_form_map(contacts: Sequence[Contact]) -> np.ndarray:
    """Constant map K (3n, 6) with ``closed_form(contacts, D2).ravel() == K @ D2``.

    For a fixed stance the closed form is linear in D2; K is computed once
    (Cholesky solve with the 6 unit wrenches) and applied to any number of
    wrenches, or to jets of D2 (:func:`apply_map`).
    """
    pos, rot, _, w = stance_arrays(contacts)
    c = pos.mean(0)
    G = _grasp_blocks(pos - c, rot)
    winv = 1.0 / w.ravel()
    om = (G * winv) @ G.T
    T = np.eye(6)
    T[:3, 3:] = -skew(c)                                     # moments to the centroid
    lam = _cho_solve(_factor(om, pos), T)                    # (6, 6) = Ω⁻¹ T
    return -(winv[:, None] * (G.T @ lam))


def apply_map(K: np.ndarray, wrench):
    """Forces ``K · D2`` reshaped to (..., n, 3), for D2 of shape (..., 6).

    Works on float arrays, numpy object arrays (CasADi ``SX`` coefficients),
    :class:`repro.scalars.intervals.Interval` arrays (outward-rounded matmul) and on
    :class:`repro.scalars.taylor.Jet` of any of these (anything exposing
    ``coefficients`` with the degree on axis 0 and the wrench on the last
    axis): the map is linear, so it is applied coefficient by coefficient,
    exactly (K itself is a float matrix: its own rounding is not enclosed).
    """
    K = np.asarray(K, dtype=float)
    if K.ndim != 2 or K.shape[1] != 6 or K.shape[0] % 3:
        raise InputError(f"K must have shape (3n, 6), got {K.shape}")
    n = K.shape[0] // 3
    coeffs = getattr(wrench, "coefficients", None)
    if coeffs is not None:
        return type(wrench)(_apply(K, n, coeffs))
    return _apply(K, n, wrench)


def _apply(K: np.ndarray, n: int, x):
    if not isinstance(x, np.ndarray) and hasattr(x, "shape") and hasattr(x, "__array_function__"):
        # e.g. repro.scalars.intervals.Interval coefficient arrays: rigorous matmul
        if tuple(x.shape[-1:]) != (6,):
            raise InputError(f"wrench must end with an axis of length 6, got shape {x.shape}")
        return np.reshape(np.matmul(x, K.T), (*x.shape[:-1], n, 3))
    x = np.asarray(x)
    if x.shape[-1:] != (6,):
        raise InputError(f"wrench must end with an axis of length 6, got shape {x.shape}")
    if x.dtype != object:
        x = x.astype(float)
        if not np.all(np.isfinite(x)):
            raise InputError("wrench contains NaN or inf")
        flat = x.reshape(-1, 6)
        out = np.empty((len(flat), K.shape[0]))
        KT = np.ascontiguousarray(K.T)
        # blocks of 1024 rows: cache-sized, and small enough that the BLAS stays on one
        # thread (a multi-threaded BLAS on a loaded machine is several times slower)
        for s in range(0, len(flat), 1024):
            np.matmul(flat[s:s + 1024], KT, out=out[s:s + 1024])
    else:
        out = np.matmul(x, K.T.astype(object))
    return out.reshape(*x.shape[:-1], n, 3)


# --------------------------------------------------------------------------------------
# batched closed form (the stance may change at every sample)
# --------------------------------------------------------------------------------------

def _as_batch(a, tail: tuple[int, ...], name: str, N: int | None):
    a = np.asarray(a, dtype=float)
    if a.shape[-len(tail):] != tail if tail else False:
        raise InputError(f"{name} must end with shape {tail}, got {a.shape}")
    if a.ndim == len(tail):
        a = a[None]
    if a.ndim != len(tail) + 1:
        raise InputError(f"{name} must have shape {tail} or (N, *{tail}), got {a.shape}")
    if N is not None and a.shape[0] not in (1, N):
        raise InputError(f"{name} has {a.shape[0]} samples, expected 1 or {N}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} contains NaN or inf")
    return a


def closed_form_batch(positions, rotations, wrenches, beta=1.0, alpha=1.0,
                      chunk: int = 2048) -> np.ndarray:
    """Closed form of Eq. 9 for N samples at once; the stance may change per sample.

    Vectorised over samples (structure of arrays, a hand-rolled batched
    Cholesky of the 6×6 Ω, no Python loop over samples); its measured rate,
    against a naive numpy batch and the scalar call, is in
    ``paper_results/bench_contact/rates.csv``.  Uses that the tangential
    weights of Eq. 9 are isotropic, so
    ``A_i W_i⁻¹ A_iᵀ = I/(β_i α_i) + (1/β_i − 1/(β_i α_i)) n_i n_iᵀ``
    (the rank-one terms vanish when every α_i = 1, which is faster).

    Args:
        positions: (N, n, 3) or (n, 3) contact points [m], world frame.
        rotations: (N, n, 3, 3) or (n, 3, 3) contact frames (columns t1, t2, n).
        wrenches: (N, 6) or (6,) wrenches D2 [N·m, N] (moments about the world origin).
        beta: weight β of Eq. 9 per contact, a scalar or an array broadcastable to (N, n).
        alpha: weight α of Eq. 9 (tangential / normal), the same.
        chunk: samples processed per block (cache size).

    Returns:
        Forces (N, n, 3) [N] in the local frames.

    Raises:
        DegenerateContactError: Ω singular for some sample (its index is named).
        InputError: NaN, inconsistent shapes, non-positive weights.
    """
    wr = np.asarray(wrenches, dtype=float)
    if wr.ndim == 1:
        wr = wr[None]
    if wr.ndim != 2 or wr.shape[1] != 6:
        raise InputError(f"wrenches must have shape (N, 6) or (6,), got {wr.shape}")
    if not np.all(np.isfinite(wr)):
        raise InputError("wrenches contain NaN or inf")
    pos = np.asarray(positions, dtype=float)
    if pos.ndim not in (2, 3) or pos.shape[-1] != 3:
        raise InputError(f"positions must have shape (N, n, 3) or (n, 3), got {pos.shape}")
    n = pos.shape[-2]
    pos = _as_batch(pos, (n, 3), "positions", None)
    rot = _as_batch(rotations, (n, 3, 3), "rotations", None)
    N = max(wr.shape[0], pos.shape[0], rot.shape[0])
    for a, nm in ((wr, "wrenches"), (pos, "positions"), (rot, "rotations")):
        if a.shape[0] not in (1, N):
            raise InputError(f"{nm} has {a.shape[0]} samples, expected 1 or {N}")
    try:
        b = np.broadcast_to(np.asarray(beta, dtype=float), (N, n))
        al = np.broadcast_to(np.asarray(alpha, dtype=float), (N, n))
    except ValueError:
        raise InputError(f"beta and alpha must broadcast to (N, n) = ({N}, {n})") from None
    if not (np.all(np.isfinite(b)) and np.all(np.isfinite(al))):
        raise InputError("beta/alpha contain NaN or inf")
    if np.any(b <= 0) or np.any(al <= 0):
        raise DegenerateContactError("beta and alpha must be > 0: a zero weight makes "
                                     "gamma = 1/weight infinite and Ω undefined")
    out = np.empty((N, n, 3))
    for s in range(0, N, chunk):
        e = min(N, s + chunk)
        sl = slice(s, e)

        def take(a, sl=sl):
            return a[sl] if a.shape[0] > 1 else a[0][None]
        out[sl] = _batch_kernel(take(pos), take(rot), take(wr), b[sl], al[sl], s)
    return out


def _psum(a, b):
    """Σ over contacts (axis 0) of a·b, arrays (n, M)."""
    return np.einsum("nm,nm->m", a, b)


def _batch_kernel(pos, rot, wr, b, al, offset):
    """One block, computed with samples on the last axis (structure of arrays)."""
    M = max(pos.shape[0], rot.shape[0], wr.shape[0], b.shape[0])
    n = pos.shape[1]
    P = np.ascontiguousarray(np.broadcast_to(pos, (M, n, 3)).transpose(2, 1, 0))  # (3, n, M)
    R = np.ascontiguousarray(np.broadcast_to(rot, (M, n, 3, 3)).reshape(M, n * 9).T)
    R = R.reshape(n, 3, 3, M)                                   # R[:, j, k] (n, M) = A_jk
    nx, ny, nz = R[:, 0, 2], R[:, 1, 2], R[:, 2, 2]              # normals (n, M)
    st = np.ascontiguousarray(1.0 / (b * al).T)                  # 1/(β α)  (n, M)
    sn = np.ascontiguousarray(1.0 / b.T)                         # 1/β
    dd = sn - st
    c = P.sum(axis=1)                                            # centroid (3, M)
    c *= 1.0 / n
    P = P - c[:, None]
    W = np.broadcast_to(wr, (M, 6)).T                            # (6, M)
    Fw = W[3:]
    D = np.empty((6, M))
    D[0] = W[0] - (c[1] * Fw[2] - c[2] * Fw[1])
    D[1] = W[1] - (c[2] * Fw[0] - c[0] * Fw[2])
    D[2] = W[2] - (c[0] * Fw[1] - c[1] * Fw[0])
    D[3:] = Fw
    px, py, pz = P
    S = st.sum(0)
    spx, spy, spz = st * px, st * py, st * pz
    Spx, Spy, Spz = spx.sum(0), spy.sum(0), spz.sum(0)
    sxx, syy, szz = _psum(spx, px), _psum(spy, py), _psum(spz, pz)
    sxy, sxz, syz = _psum(spy, px), _psum(spz, px), _psum(spz, py)
    O = [[None] * 6 for _ in range(6)]
    # isotropic part Σ s_t [[|p|² I − p pᵀ, P̂], [P̂ᵀ, I]]
    O[0][0], O[1][1], O[2][2] = syy + szz, sxx + szz, sxx + syy
    O[1][0], O[2][0], O[2][1] = -sxy, -sxz, -syz
    O[3][3], O[4][4], O[5][5] = S, S.copy(), S.copy()
    O[4][3], O[5][3], O[5][4] = np.zeros(M), np.zeros(M), np.zeros(M)
    z = np.zeros(M)
    # Ω_fm = Ω_mfᵀ with Ω_mf = Σ s_t P̂ (rows moments, columns forces)
    Ph = [[z, -Spz, Spy], [Spz, z, -Spx], [-Spy, Spx, z]]
    for i in range(3):
        for j in range(3):
            O[3 + j][i] = Ph[i][j].copy()
    if np.any(dd != 0):
        # rank-one terms Σ d_i g_i g_iᵀ, g_i = [p_i × n_i; n_i] (Plücker line of the normal)
        g = np.empty((6, n, M))
        g[0] = py * nz - pz * ny
        g[1] = pz * nx - px * nz
        g[2] = px * ny - py * nx
        g[3], g[4], g[5] = nx, ny, nz
        dg = g * dd
        for i in range(6):
            for j in range(i + 1):
                O[i][j] = O[i][j] + _psum(dg[i], g[j])
    # Cholesky Ω = L Lᵀ (lower triangle), structure of arrays
    L = [[None] * 6 for _ in range(6)]
    inv = [None] * 6
    for j in range(6):
        s = O[j][j]
        for k in range(j):
            s = s - L[j][k] * L[j][k]
        bad = s <= PIVOT_TOL * np.maximum(O[j][j], np.finfo(float).tiny)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise DegenerateContactError(
                f"sample {offset + i}: " + _degeneracy_reason((P[:, :, i] + c[:, i:i + 1]).T))
        L[j][j] = np.sqrt(s)
        inv[j] = 1.0 / L[j][j]
        for i in range(j + 1, 6):
            s = O[i][j]
            for k in range(j):
                s = s - L[i][k] * L[j][k]
            L[i][j] = s * inv[j]
    y = [None] * 6
    for i in range(6):
        s = D[i]
        for k in range(i):
            s = s - L[i][k] * y[k]
        y[i] = s * inv[i]
    lam = [None] * 6
    for i in range(5, -1, -1):
        s = y[i]
        for k in range(i + 1, 6):
            s = s - L[k][i] * lam[k]
        lam[i] = s * inv[i]
    lm, lf = lam[:3], lam[3:]
    # v_i = λ_f + λ_m × p_i (world);  F_i(local) = −diag(s_t, s_t, s_n) A_iᵀ v_i
    vx = lf[0] + (lm[1] * pz - lm[2] * py)
    vy = lf[1] + (lm[2] * px - lm[0] * pz)
    vz = lf[2] + (lm[0] * py - lm[1] * px)
    Fl = np.einsum("njkm,jnm->knm", R, np.stack([vx, vy, vz]))   # A_iᵀ v_i
    Fl[:2] *= st
    Fl[2] *= sn
    Fl *= -1.0
    return Fl.transpose(2, 1, 0)
