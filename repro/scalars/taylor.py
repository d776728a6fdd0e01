"""Truncated Taylor arithmetic (``Jet``) over generic coefficients: the public API.

A :class:`Jet` is the truncated Taylor series of an array-valued quantity
about a time ``t0``::

    f(t0 + τ) = Σ_{k=0..n} c_k τ^k        (τ: local time [s], n: the order)

stored as ``jet.coefficients`` of shape ``(n + 1, *jet.shape)`` (axis 0 is the
degree; ``c_k`` has the units of ``f`` divided by ``s^k``).  Arithmetic is the
truncated arithmetic of power series: every result is exact up to degree ``n``
(the Taylor polynomial of the result), degree ``> n`` terms are dropped.  For
exact polynomial products (degree ``n + m``) and integrals see
:mod:`repro.scalars.polynomials` and :meth:`Jet.full_product` / :meth:`Jet.integral`.

This is the Python counterpart of the paper's "C++-template model function"
(Lengagne et al. 2010, Sec. 1, Eq. 2): code written once with this module's
functions (:func:`sin`, :func:`cos`, :func:`sincos`, :func:`exp`, :func:`log`,
:func:`sqrt`, :func:`atan2`, :func:`power`, :func:`stack`, :func:`matmul`,
:func:`cross`, :func:`sum`, ...) runs unchanged on plain floats / numpy arrays
and on jets, and the jets themselves run on every coefficient backend.

This module gathers the public names of the parts, one concept each:

=====================================  ==================================================
:mod:`repro.scalars.coefficients`      the coefficient backends (numpy floats, CasADi
                                       SX/MX, mpmath, ``Interval``): the contract
                                       (:data:`COEFFICIENT_API`, :data:`COEFFICIENT_UFUNCS`)
                                       and the elementwise dispatch
:mod:`repro.scalars.jet`               the :class:`Jet` type, :func:`sx_jet`,
                                       :func:`to_casadi`
:mod:`repro.scalars.arrays`            :func:`asjet`, :func:`stack`, :func:`concatenate`,
                                       :func:`sum`, :func:`zeros_like`, :func:`ones_like`
:mod:`repro.scalars.arithmetic`        ``+ - * /`` and integer powers (truncated)
:mod:`repro.scalars.elementary`        :func:`sin` ... :func:`power`
:mod:`repro.scalars.linalg`            :func:`matmul`, :func:`matvec`, :func:`cross`,
                                       :func:`skew`, :func:`dot`, :func:`norm`
:mod:`repro.scalars.costs`             representative costs (``python -m
                                       repro.scalars.taylor`` prints them)
=====================================  ==================================================

Coefficient backends (see CONTRIBUTING.md, "Generic scalars", and
:mod:`repro.scalars.coefficients`)
--------------------------------------------------------------------
1. numpy float arrays (the numeric backend; domain errors are checked and
   raise :class:`repro.errors.DomainError`);
2. numpy object arrays of ``casadi.SX`` scalars (symbolic coefficients whose
   exact Jacobians CasADi computes; see :func:`sx_jet`, :func:`to_casadi`).
   ``casadi.MX`` scalars work too for every operation (tested), but MX graphs
   of scalar operations are slower to build and evaluate than SX on large
   graphs (about 12x on a 36-body tree per issue 3); use SX.  Object arrays
   of ``mpmath.mpf`` also work (all transcendental functions are dispatched
   per element), which the tests use for high-precision references;
   numpy's floating-point warnings from CasADi's MX constant folding are
   silenced in the divisions;
3. ``repro.scalars.intervals.Interval`` arrays (rigorous enclosures).

Vectorisation
-------------
The batch lives in the value shape: ``Jet.variable(t0, n)`` with ``t0`` of
shape ``(n_intervals,)`` expands the time on every interval at once, and every
operation acts on the whole batch with one numpy operation per degree (or per
pair of degrees for the Cauchy products); there is no Python loop over batch
elements.  Costs: :mod:`repro.scalars.costs`.

Errors
------
* :class:`repro.errors.InputError` (a ``ValueError``): bad construction
  arguments, mismatched orders of two jets, incompatible shapes, unsupported
  arguments;
* :class:`repro.errors.DomainError`: a function evaluated outside the domain
  where its Taylor series exists (numeric backend).
"""

from __future__ import annotations

from repro.scalars.arrays import asjet, concatenate, ones_like, stack, sum, zeros_like
from repro.scalars.coefficients import COEFFICIENT_API, COEFFICIENT_UFUNCS
from repro.scalars.costs import measure_costs
from repro.scalars.elementary import (
    acos,
    asin,
    atan,
    atan2,
    cos,
    cosh,
    exp,
    log,
    power,
    sin,
    sincos,
    sinh,
    sqrt,
    square,
    tan,
    tanh,
)
from repro.scalars.jet import Jet, is_jet, order_of, sx_jet, to_casadi
from repro.scalars.linalg import cross, dot, matmul, matvec, norm, skew

__all__ = [
    "COEFFICIENT_API",
    "COEFFICIENT_UFUNCS",
    "Jet",
    "acos",
    "asin",
    "asjet",
    "atan",
    "atan2",
    "concatenate",
    "cos",
    "cosh",
    "cross",
    "dot",
    "exp",
    "is_jet",
    "log",
    "matmul",
    "matvec",
    "measure_costs",
    "norm",
    "ones_like",
    "order_of",
    "power",
    "sin",
    "sincos",
    "sinh",
    "skew",
    "sqrt",
    "square",
    "stack",
    "sum",
    "tan",
    "tanh",
    "to_casadi",
    "sx_jet",
    "zeros_like",
]

if __name__ == "__main__":  # pragma: no cover
    for key, val in measure_costs().items():
        print(f"{key:32s} {val:.6g}")
