"""Values, Jacobian and curvature of a map of Taylor jets, from the top coefficient row.

Setting: y = F(x) computed in truncated Taylor arithmetic (:mod:`repro.scalars.taylor`)
from input jets x(t) = Σ_j x_j τ^j of order n (several inputs, e.g. q, q̇, q̈, or q and
contact forces), y(t) = Σ_k y_k τ^k the jet of f(x(t)) for a smooth f.  Every
coefficient is exact, so the derivatives of the coefficient map have the structure of
the jets of the derivatives of f along x(t) (Toeplitz in the coefficient indices):

    ∂y_k / ∂x_j        = [f'(x(t))]_{k-j}              (0 for j > k),
    ∂²y_k / ∂x_i ∂x_j  = [f''(x(t))]_{k-i-j}           (0 for i + j > k),

with [g]_l the l-th Taylor coefficient of g(x(t)).  Hence

* the whole Jacobian (n + 1) n_out × (n + 1) n_in is given by its last block row:
  [f']_l = ∂y_n / ∂x_{n-l}, l = 0..n — one symbolic Jacobian of the n_out top outputs
  (on HRP-2's torques, order 4: 1.09 million SX operations instead of 2.72 million for
  the Jacobian of all coefficients with respect to the spline's control points);
* the Hessian of a weighted sum Σ_k μ_k · y_k with respect to (x_i, x_j) depends on
  i + j = s only: H_s = ∇²_{x_0} Σ_l μ_{l+s} · y_l, one symbolic Hessian with respect to
  the n_in constant terms x_0, evaluated for the n + 1 shifted weights.

A :class:`JetFunction` holds the CasADi functions of y, of the top-row Jacobian (split
into output blocks of bounded size, so that each compiles in seconds) and optionally of
H_s, compiled and cached through :mod:`repro.dynamics.codegen` (or in CasADi's virtual
machine), and evaluates them over a batch of instances (intervals) at once.

Input layout of one instance: the input jets one after the other, each degree-major
(coefficient j of entry e of input s at ``offset_s + j * dim_s + e``), the layout of
:func:`repro.scalars.taylor.sx_jet`.  Derivative layout: ``D[l, r, g]`` = [∂f_r/∂x_g]_l
with g running over the *entries* of all inputs (Σ dim_s of them, input by input).
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from repro.dynamics import codegen
from repro.errors import GraphTooLargeError, InputError

#: Largest SX operation count of one compiled function block (a gcc -O0 process takes
#: ~40 µs and ~5 kB of memory per operation: 200,000 -> ~1 GB).
CHUNK_INSTRUCTIONS = 200_000
#: Largest estimated SX operation count of a curvature (Hessian) graph that is built.
MAX_CURVATURE_INSTRUCTIONS = 3_000_000

#: fn(list of input jets) -> output jet of shape (n_out,) (SX coefficients).
JetMap = Callable[[list], Any]


class JetFunction:
    """y = F(x) on Taylor jets of order n, with its Toeplitz Jacobian and curvature.

    Args:
        name: label (logs, cache manifest).
        fn: builds the output jet from the input jets (see :data:`JetMap`).
        inputs: (name, dim) of each input jet.
        n_out: number of outputs.
        order: jet order n.
        description: JSON-able, everything besides ``order``/``inputs``/``n_out`` that
            determines ``fn``'s graph (model fingerprint, points, source fingerprint):
            the cache key (:func:`repro.dynamics.codegen.load_library`).
        backend: ``"compiled"`` (default) or ``"vm"``.
        curvature: also load or build the Hessian function H_s now (else on first use;
            refused with :class:`~repro.errors.GraphTooLargeError` above
            ``max_curvature_instructions``).
        chunk_instructions: largest SX operation count of one Jacobian block.
        max_curvature_instructions: size limit of the estimated Hessian graph.

    Attributes:
        library: the :class:`~repro.dynamics.codegen.Library`; ``backend`` (what the
            functions are), ``n_in`` (Σ dim), ``n_x`` ((n + 1) n_in), ``order``,
            ``n_out``, ``info`` (SX operation counts, build times, blocks).
    """

    def __init__(self, name: str, fn: JetMap, inputs: Sequence[tuple[str, int]], n_out: int,
                 order: int, description: dict[str, Any], backend: str = "compiled",
                 curvature: bool = False, chunk_instructions: int = CHUNK_INSTRUCTIONS,
                 max_curvature_instructions: int = MAX_CURVATURE_INSTRUCTIONS,
                 jobs: int | None = None):
        if not isinstance(order, (int, np.integer)) or isinstance(order, bool) or order < 0:
            raise InputError(f"order: expected an integer >= 0, got {order!r}")
        self.name, self.fn = name, fn
        self._cname = "jf_" + "_".join(w for w in re.split(r"[^A-Za-z0-9]+", name) if w)
        self.inputs = [(str(a), int(b)) for a, b in inputs]
        if not self.inputs or any(d < 1 for _, d in self.inputs):
            raise InputError("inputs: expected (name, dim >= 1) pairs")
        self.order, self.n_out = int(order), int(n_out)
        n1 = self.order + 1
        self.dims = np.array([d for _, d in self.inputs])
        self.n_in = int(self.dims.sum())
        self.n_x = n1 * self.n_in
        self.offsets = np.concatenate([[0], np.cumsum(n1 * self.dims)[:-1]]).astype(int)
        self.value_offsets = np.concatenate([[0], np.cumsum(self.dims)[:-1]]).astype(int)
        # column of x holding coefficient j of value entry g: xcol[j, g]
        self.xcol = np.concatenate([self.offsets[s] + np.arange(n1)[:, None] * d
                                    + np.arange(d)[None, :]
                                    for s, d in enumerate(self.dims)], axis=1)
        self._chunk = int(chunk_instructions)
        self.max_curvature_instructions = int(max_curvature_instructions)
        self._desc = {"kind": "jet-function", "name": name, "order": self.order,
                      "inputs": self.inputs, "n_out": self.n_out, "fn": description}
        self._backend_request, self._jobs = backend, jobs
        t0 = time.perf_counter()
        self.library = codegen.load_library({**self._desc, "chunk_instructions": self._chunk},
                                            self._build, backend=backend, jobs=jobs)
        self.load_time = time.perf_counter() - t0
        self.backend = self.library.backend
        self.info = self.library.info
        meta = self.library.meta
        self._chunks = [(self.library.functions[f"jac{c}"], meta[f"jac{c}_target"])
                        for c in range(int(self.info["n_chunks"]))]
        self._values = self.library.functions["values"]
        self.curvature_library: codegen.Library | None = None
        self._hess = None
        self._maps: dict[tuple[str, int], Any] = {}
        #: threads of CasADi's map over instances (1: serial; results do not depend on it)
        self.threads = 1
        if curvature:
            self.enable_curvature()

    def enable_curvature(self) -> None:
        """Load (warm) or build the Hessian function H_s.

        A library of its own, so that the values and Jacobian never wait for it.

        Raises:
            GraphTooLargeError: its estimated size exceeds ``max_curvature_instructions``
                (checked from the gradient's size before the Hessian is built).
        """
        if self._hess is not None:
            return
        desc = {**self._desc, "part": "curvature", "limit": self.max_curvature_instructions}
        lib = codegen.load_library(desc, self._build_curvature, backend=self._backend_request,
                                   jobs=self._jobs)
        self.curvature_library = lib
        self._hess = [(lib.functions[f"hess{b}"], lib.meta[f"hess{b}_rows"],
                       lib.meta[f"hess{b}_cols"]) for b in range(lib.info["curvature_blocks"])]

    # ------------------------------------------------------------------ build
    def _symbols(self):
        import casadi as ca

        from repro.scalars.taylor import sx_jet

        x = ca.SX.sym("x", self.n_x)
        jets = []
        for s, (_, d) in enumerate(self.inputs):
            o = self.offsets[s]
            jets.append(sx_jet(x[o:o + (self.order + 1) * d], self.order, (d,)))
        return x, jets

    def _outputs(self, jets):
        import casadi as ca

        from repro.scalars.taylor import Jet

        y = self.fn(jets)
        if not isinstance(y, Jet) or tuple(y.shape) != (self.n_out,) or y.order != self.order:
            raise InputError(f"{self.name}: fn must return a jet of shape ({self.n_out},) and "
                             f"order {self.order}")
        c = np.asarray(y.coefficients, dtype=object)
        return ca.vertcat(*[e if isinstance(e, ca.SX) else ca.SX(float(e))
                            for e in c.reshape(-1)])

    def _build(self):
        import casadi as ca

        t0 = time.perf_counter()
        x, jets = self._symbols()
        Y = self._outputs(jets)
        n, no = self.order, self.n_out
        funcs: dict[str, Any] = {"values": ca.Function(f"{self._cname}_values", [x], [Y])}
        graph_s = time.perf_counter() - t0
        info: dict[str, Any] = {"name": self.name, "values_instructions":
                                int(funcs["values"].n_instructions()), "graph_s": graph_s}
        meta: dict[str, np.ndarray] = {}
        # top-row Jacobian in output blocks of bounded size (per-row costs, packed greedily)
        t0 = time.perf_counter()
        top = Y[n * no:(n + 1) * no]
        Jtop = ca.jacobian(top, x)
        # each block's graph is the part of the whole one its rows need
        cost = [int(ca.Function("c", [x], [Jtop[r, :]]).n_instructions()) for r in range(no)]
        chunks, cur, acc = [], [], 0
        for r in range(no):
            if cur and acc + cost[r] > self._chunk:
                chunks.append(cur)
                cur, acc = [], 0
            cur.append(r)
            acc += cost[r]
        chunks.append(cur)
        total = 0
        for c, rows in enumerate(chunks):
            J = Jtop[rows, :]
            rr, cc = J.sparsity().get_triplet()
            rr = np.asarray(rows)[np.asarray(rr, dtype=int)]
            cc = np.asarray(cc, dtype=int)
            nz = J.nonzeros()
            f = ca.Function(f"{self._cname}_jac{c}", [x],
                            [ca.vertcat(*nz) if nz else ca.SX(0, 1)])
            total += int(f.n_instructions())
            funcs[f"jac{c}"] = f
            meta[f"jac{c}_target"] = self._targets(rr, cc)
        info.update(n_chunks=len(chunks), chunk_rows=[len(r) for r in chunks],
                    jacobian_instructions=total, jacobian_s=time.perf_counter() - t0)
        return funcs, meta, info

    def _build_curvature(self):
        import casadi as ca

        t0 = time.perf_counter()
        x, jets = self._symbols()
        Y = self._outputs(jets)
        n, no = self.order, self.n_out
        nu = ca.SX.sym("nu", (n + 1) * no)
        x0 = ca.vertcat(*[x[int(self.xcol[0, g])] for g in range(self.n_in)])
        grad = ca.gradient(ca.dot(nu, Y), x0)
        g_instr = int(ca.Function("g", [x, nu], [grad]).n_instructions())
        est = self.curvature_estimate(g_instr)
        info: dict[str, Any] = {"name": f"{self.name} curvature", "gradient_instructions": g_instr,
                                "curvature_estimate": est}
        if est > self.max_curvature_instructions:
            raise GraphTooLargeError(
                f"{self.name}: the curvature graph would have ~{est:,} SX operations "
                f"(gradient {g_instr:,} x {self.n_in} inputs / 2), above the limit "
                f"{self.max_curvature_instructions:,} (max_curvature_instructions): not built",
                estimate=est, limit=self.max_curvature_instructions)
        H = ca.tril(ca.jacobian(grad, x0))
        full = int(ca.Function("h", [x, nu], [H]).n_instructions())
        # output blocks of bounded size (rows of the lower triangle; each block's graph is
        # the part of the whole one it needs, so mostly the gradient plus its rows)
        n_blocks = 1 if full <= self._chunk else -(-full // max(self._chunk - g_instr,
                                                                self._chunk // 4))
        funcs, meta, total = {}, {}, 0
        for b, rows in enumerate(np.array_split(np.arange(self.n_in), n_blocks)):
            Hb = H[[int(r) for r in rows], :]
            hr, hc = Hb.sparsity().get_triplet()
            nz = Hb.nonzeros()
            f = ca.Function(f"{self._cname}_hess{b}", [x, nu],
                            [ca.vertcat(*nz) if nz else ca.SX(0, 1)])
            total += int(f.n_instructions())
            funcs[f"hess{b}"] = f
            meta[f"hess{b}_rows"] = rows[np.asarray(hr, dtype=int)]
            meta[f"hess{b}_cols"] = np.asarray(hc, dtype=int)
        info.update(curvature_instructions=total, curvature_blocks=n_blocks,
                    curvature_whole_instructions=full, curvature_s=time.perf_counter() - t0)
        return funcs, meta, info

    def curvature_estimate(self, gradient_instructions: int) -> int:
        """Estimated SX operations of H = ∂(∇_{x0} L)/∂x0 from the gradient's count.

        Forward mode, one sweep per input entry, discounted by half for the sparsity
        (measured: the true count is 0.3 - 0.7 of this estimate on the torques of hrp2_2d
        and hrp2 and on HRP-2's sphere distances; ``make bench-dynamics``).
        """
        return int(gradient_instructions * max(1, self.n_in) // 2)

    def _targets(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Flat positions in D (n + 1, n_out, n_in) of top-row Jacobian entries.

        Entry ∂y_{n, r}/∂x[col] goes to lag l = n - j for coefficient j of value entry g.
        """
        n1 = self.order + 1
        j = np.empty(cols.size, dtype=int)
        g = np.empty(cols.size, dtype=int)
        for s, d in enumerate(self.dims):
            o = self.offsets[s]
            sel = (cols >= o) & (cols < o + n1 * d)
            j[sel] = (cols[sel] - o) // d
            g[sel] = self.value_offsets[s] + (cols[sel] - o) % d
        lag = self.order - j
        return (lag * self.n_out + rows) * self.n_in + g

    # ------------------------------------------------------------------ evaluate
    def _call(self, key: str, f, args: list[np.ndarray], n_res: list[int]) -> list[np.ndarray]:
        """Evaluate ``f`` mapped over the N rows of every argument.

        Each argument is (N, m) in C order = CasADi's column-major (m, N); the results
        are written straight into new numpy arrays (CasADi's zero-copy buffer: no DM
        conversion).
        """
        N = args[0].shape[0]
        k = (key, N)
        if k not in self._maps:
            mapped = (f.map(N, "thread", self.threads) if self.threads > 1 else f.map(N))
            self._maps[k] = mapped.buffer()
        buf, ev = self._maps[k]
        args = [np.ascontiguousarray(a, dtype=float) for a in args]
        res = [np.empty((N, m)) for m in n_res]
        for i, a in enumerate(args):
            buf.set_arg(i, memoryview(a))
        for i, r in enumerate(res):
            buf.set_res(i, memoryview(r))
        ev()
        return res

    def _check_X(self, X) -> np.ndarray:
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.n_x:
            raise InputError(f"{self.name}: X must be (N, {self.n_x}), got {X.shape}")
        return X

    def values(self, X) -> np.ndarray:
        """Output coefficients (N, n + 1, n_out) of N instances X (N, n_x)."""
        X = self._check_X(X)
        n_y = (self.order + 1) * self.n_out
        Y, = self._call("values", self._values, [X], [n_y])
        return Y.reshape(X.shape[0], self.order + 1, self.n_out)

    def derivatives(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Values and the jets of the first derivatives of N instances X (N, n_x).

        Returns:
            (Y (N, n + 1, n_out), D (N, n + 1, n_out, n_in)) with
            D[i, l, r, g] = [∂f_r/∂x_g]_l = ∂y_{k,r}/∂x_{k-l, g}.
        """
        X = self._check_X(X)
        N = X.shape[0]
        Y = self.values(X)
        D = np.zeros((N, (self.order + 1) * self.n_out * self.n_in))
        for c, (f, target) in enumerate(self._chunks):
            if target.size:
                D[:, target], = self._call(f"jac{c}", f, [X], [target.size])
        return Y, D.reshape(N, self.order + 1, self.n_out, self.n_in)

    def hessians(self, X, nu) -> np.ndarray:
        """H (N, n_in, n_in) = ∇²_{x0} Σ_{k,r} ν[i, k, r] y_{k,r} at each instance.

        Instances whose weights are all zero are not evaluated (their H is zero).

        Args:
            X: (N, n_x) instances.
            nu: (N, n + 1, n_out) weights.
        """
        self.enable_curvature()
        X = self._check_X(X)
        N = X.shape[0]
        nu = np.asarray(nu, dtype=float).reshape(N, -1)
        if nu.shape[1] != (self.order + 1) * self.n_out:
            raise InputError(f"{self.name}: nu must be (N, {self.order + 1}, {self.n_out})")
        H = np.zeros((N, self.n_in, self.n_in))
        live = np.flatnonzero(np.any(nu != 0.0, axis=1))  # zero weights: zero Hessian
        if live.size == 0:
            return H
        Xl, nul = X[live], nu[live]
        for b, (f, hr, hc) in enumerate(self._hess):
            if hr.size:
                vals, = self._call(f"hess{b}", f, [Xl, nul], [hr.size])
                H[live[:, None], hr[None, :], hc[None, :]] = vals
                off = hr != hc
                H[live[:, None], hc[off][None, :], hr[off][None, :]] = vals[:, off]
        return H

    def shifted_hessians(self, X, mu) -> np.ndarray:
        """The Hessian blocks of Σ_k μ_k · y_k with respect to (x_i, x_j), i + j = s.

        Args:
            X: (N, n_x) instances.
            mu: (N, n + 1, n_out) weights of the output coefficients.

        Returns:
            H_s (N, n + 1, n_in, n_in) = ∇²_{x0} Σ_l μ[i, l + s] · y_l for s = 0..n.
        """
        mu = np.asarray(mu, dtype=float)
        N, n1 = mu.shape[0], self.order + 1
        nus = np.zeros((N, n1, n1, self.n_out))
        for s in range(n1):
            nus[:, s, :n1 - s] = mu[:, s:]
        Xr = np.repeat(self._check_X(X), n1, axis=0)
        return self.hessians(Xr, nus.reshape(N * n1, n1, self.n_out)).reshape(
            N, n1, self.n_in, self.n_in)


def toeplitz_chain(D: np.ndarray, A: np.ndarray) -> np.ndarray:
    """Jacobian blocks of the output coefficients w.r.t. a window of control points.

    Args:
        D: (N, n + 1, n_out, m) jets of the first derivatives (lag l) with respect to m
            input value entries (a subset of :meth:`JetFunction.derivatives`' columns).
        A: (N, n + 1, m, W) the input coefficients' Jacobian: ∂x_{j, g}/∂w for the
            window's W parameters (linear in them).

    Returns:
        (N, n + 1, n_out, W): ∂y_k/∂w = Σ_{j <= k} D[k - j] A[j].
    """
    N, n1, no, m = D.shape
    W = A.shape[-1]
    # one batched product with the block lower-triangular Toeplitz matrix [k, j] = D[k - j]
    Dt = np.zeros((N, n1, no, n1, m))
    for k in range(n1):
        for j in range(k + 1):
            Dt[:, k, :, j] = D[:, k - j]
    return np.matmul(Dt.reshape(N, n1 * no, n1 * m), A.reshape(N, n1 * m, W)).reshape(
        N, n1, no, W)


__all__ = ["CHUNK_INSTRUCTIONS", "MAX_CURVATURE_INSTRUCTIONS", "JetFunction", "toeplitz_chain"]
