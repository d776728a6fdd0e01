"""Representative costs of the jet arithmetic (``python -m repro.scalars.costs``).

Measured on the development machine (2 cores shared with other jobs, numpy
2.4, casadi 3.8) with :func:`measure_costs`; means over 200 calls, ranges
over three runs:

* batched numeric composite: the product ``Rz(q1) @ Ry(q2) @ Rz(q3)`` of three
  3×3 rotation-matrix jets with ``q_i(t)`` cubic polynomials of time, on 50
  intervals at once, order 4 (jets of shape (50, 3, 3)), including building
  the rotation matrices: 0.66–0.76 ms per call (≈14 µs per interval); of
  which the two batched jet matmuls take 0.10 ms, one elementwise
  (50, 3, 3) jet product 25 µs, one batched ``sincos`` 45–65 µs, adding a
  constant 4 µs.  The cost is dominated by numpy call overhead (one call per
  degree or pair of degrees), so it grows slowly with the batch: batch the
  intervals.
* CasADi: the positions of the 5 joints of a planar 5-link chain
  (``x_i = Σ_{j<=i} l_j cos(θ_1 + ... + θ_j)``, same for y), every joint angle a
  jet of order 4 whose 5 coefficients are symbols (25 inputs, 50 output
  coefficients): 366 SX nodes (416 instructions), 7–20 ms to build the jets
  and the ``casadi.Function``, 18–47 µs per numeric evaluation from Python
  (call overhead dominates at this size); its full Jacobian function has
  2268 nodes.  With MX symbols the same graph has 472 nodes and builds in
  10–18 ms; at this size MX and SX evaluations cost the same within the
  noise (issue 3 measured MX about 12× slower than SX for a 36-body tree:
  prefer SX, build one interval and ``map`` it).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import casadi
import numpy as np

from repro.scalars.arrays import ones_like, stack, zeros_like
from repro.scalars.elementary import sincos
from repro.scalars.jet import Jet, sx_jet, to_casadi

__all__ = ["measure_costs"]


def _rotation(axis: str, q: Any) -> Any:
    """Elementary rotation matrix about x, y or z by angle q [rad] (generic)."""
    s, c = sincos(q)
    one, zero = ones_like(q), zeros_like(q)
    rows = {
        "x": [[one, zero, zero], [zero, c, -s], [zero, s, c]],
        "y": [[c, zero, s], [zero, one, zero], [-s, zero, c]],
        "z": [[c, -s, zero], [s, c, zero], [zero, zero, one]],
    }[axis]
    return stack([stack(r, axis=-1) for r in rows], axis=-2)


def _planar_chain(theta: Any, lengths: Sequence[float]) -> Any:
    """Joint positions [m] (shape (n_links, 2)) of a planar chain (generic).

    ``theta``: the relative joint angles [rad].
    """
    x = y = phi = 0.0
    points = []
    for i, length in enumerate(lengths):
        phi = phi + theta[i]
        s, c = sincos(phi)
        x = x + length * c
        y = y + length * s
        points.append(stack([x, y]))
    return stack(points)


def measure_costs(repeats: int = 200) -> dict[str, float]:
    """Measure the representative costs quoted in the module docstring.

    Returns:
        dict with the median-free mean times [s] of the batched numeric
        rotation composite (batch 50, order 4) and of its parts, and the SX
        node count, instruction count and build time [s] of the planar 5-link
        chain at order 4 (plus the MX build time and per-call evaluation
        times [s] of both).
    """
    rng = np.random.default_rng(0)
    t = Jet.variable(np.linspace(0.0, 1.0, 50, endpoint=False), 4)
    a = rng.normal(size=(3, 4))

    def composite() -> Jet:
        q = [a[i, 0] + a[i, 1] * t + a[i, 2] * t * t + a[i, 3] * t * t * t for i in range(3)]
        return _rotation("z", q[0]) @ _rotation("y", q[1]) @ _rotation("z", q[2])

    def timed(fn: Any) -> float:
        fn()
        start = time.perf_counter()
        for _ in range(repeats):
            fn()
        return (time.perf_counter() - start) / repeats

    q = [a[i, 0] + a[i, 1] * t for i in range(3)]
    Rs = [_rotation("z", q[0]), _rotation("y", q[1]), _rotation("z", q[2])]
    out: dict[str, float] = {
        "rotation_composite_s": timed(composite),
        "two_matmuls_s": timed(lambda: Rs[0] @ Rs[1] @ Rs[2]),
        "elementwise_product_s": timed(lambda: Rs[0] * Rs[1]),
        "sincos_s": timed(lambda: sincos(q[0])),
    }
    lengths = (0.3, 0.25, 0.2, 0.15, 0.1)
    xv = rng.normal(size=25)
    for kind in ("SX", "MX"):
        start = time.perf_counter()
        th = sx_jet("th", 4, (5,), symbol_type=kind)
        f = casadi.Function("chain", [to_casadi(th)], [to_casadi(_planar_chain(th, lengths))])
        out[f"chain_{kind}_build_s"] = time.perf_counter() - start
        out[f"chain_{kind}_nodes"] = float(f.n_nodes())
        out[f"chain_{kind}_instructions"] = float(f.n_instructions())
        out[f"chain_{kind}_eval_s"] = timed(lambda f=f: f(xv))
    return out


if __name__ == "__main__":  # pragma: no cover
    for key, val in measure_costs().items():
        print(f"{key:32s} {val:.6g}")
