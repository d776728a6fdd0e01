"""Generic scalars: Taylor jets, interval arithmetic, exact polynomials (the bottom layer).

Modules, in dependency order (each imports only those before it):

* :mod:`repro.scalars.intervals`: interval arithmetic with outward rounding
  (:class:`Interval`);
* :mod:`repro.scalars.coefficients`: the coefficient backends of the jets
  (numpy floats, CasADi SX/MX, mpmath, ``Interval``) and their contract;
* :mod:`repro.scalars.polynomials`: exact power-basis products, integrals,
  derivatives;
* :mod:`repro.scalars.jet`: the :class:`Jet` type (truncated Taylor series);
* :mod:`repro.scalars.arrays`, :mod:`repro.scalars.arithmetic`,
  :mod:`repro.scalars.elementary`, :mod:`repro.scalars.linalg`: lifting and
  stacking, ``+ - * /``, elementary functions, linear algebra of jets;
* :mod:`repro.scalars.costs`: representative costs;
* :mod:`repro.scalars.taylor`: the public API of the jets in one namespace
  (``from repro.scalars import taylor as tl; tl.sin(tl.Jet.variable(t0, 4))``).

This package exports the jet API (the names of :mod:`repro.scalars.taylor`),
:class:`Interval` and the polynomial helpers; the interval functions
(``repro.scalars.intervals.sin``, ...) stay in their module, since their
names are those of the jet functions.  Importing any module of the package
runs this file, which imports every part: the numpy-protocol tables of
:class:`Jet` (:data:`repro.scalars.jet.JET_UFUNCS`) are then complete.
"""

from repro.scalars import arithmetic, arrays, elementary, linalg  # noqa: F401 (registration)
from repro.scalars.intervals import Interval
from repro.scalars.polynomials import (
    poly_antiderivative,
    poly_derivative,
    poly_eval,
    poly_integral,
    poly_mul,
)
from repro.scalars.taylor import *  # noqa: F403 (the jet API, listed in taylor.__all__)
from repro.scalars.taylor import __all__ as _JET_API

__all__ = [
    *_JET_API,
    "Interval",
    "poly_antiderivative",
    "poly_derivative",
    "poly_eval",
    "poly_integral",
    "poly_mul",
]
