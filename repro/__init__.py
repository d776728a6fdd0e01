"""repro: a reproduction of Lengagne, Mathieu, Kheddar, Yoshida (RSJ 2010).

"Multi-Contact Motion Generation: Continuous Constraints and Contact Forces".
The packages are layered in dependency order (a package imports only those
before it): ``errors`` / ``units``, ``scalars`` (Taylor jets, intervals,
polynomials), ``curves`` (B-splines), ``bounds`` (Bernstein enclosures,
evaluators, Taylor models, certificates), ``models``, ``dynamics``,
``contact``, ``postures``, ``trajectory``, ``motion`` (scenario -> problem ->
NLP -> solve), ``verification``, ``peers``, ``results``, ``studies``, ``app``
(cli, checks, report).  CONTRIBUTING.md has one line per package.
"""

__version__ = "0.1.0"
