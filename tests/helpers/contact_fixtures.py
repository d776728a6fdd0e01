"""Stances shared by the contact tests (explicit public geometry, no robot model)."""

import numpy as np

from repro.contact import Contact, weight_wrench
from repro.contact.stances import rectangle_contacts

MASS = 58.0   # HRP-2 [kg] (Kaneko et al. 2004)


def double_support(mu=0.5, beta=1.0, alpha=1.0):
    """HRP-2 soles, 0.2172 x 0.138 m, 0.19 m apart laterally (4 corners each)."""
    return (rectangle_contacts([0.05, 0.095, 0.0], 0.0, mu=mu, beta=beta, alpha=alpha,
                               name="l")
            + rectangle_contacts([0.05, -0.095, 0.0], 0.0, mu=mu, beta=beta, alpha=alpha,
                                 name="r"))


def flexing(mu=0.5, beta_hands=1.0, alpha=1.0, tilt=0.0):
    """Feet + both hands on a table 0.45 m ahead at 0.8 m (the flexing stance).

    ``tilt`` [rad] tilts the hand contact normals about y (non-horizontal surfaces).
    """
    n = (-np.sin(tilt), 0.0, np.cos(tilt))
    hands = [Contact.from_normal([0.45, s * 0.25, 0.8], n, mu, beta_hands, alpha, f"h{s}")
             for s in (1, -1)]
    return double_support(mu, 1.0, alpha) + hands


def random_stance(rng, n=10, spread=0.5, offset=(2.0, -1.0, 0.5)):
    """Random contacts far from the origin with random normals and weights."""
    out = []
    for i in range(n):
        nrm = rng.standard_normal(3)
        nrm[2] = abs(nrm[2]) + 0.5
        out.append(Contact.from_normal(np.asarray(offset) + rng.uniform(-spread, spread, 3),
                                       nrm, rng.uniform(0.3, 1.0), rng.uniform(0.3, 3.0),
                                       rng.uniform(0.3, 5.0), f"c{i}"))
    return out


def static_wrench(com=(0.08, 0.0, 0.75), mass=MASS):
    return weight_wrench(mass, com)
