"""Building stances: from explicit geometry, or from a robot model at a configuration.

Geometry defaults are HRP-2's public sole size, 0.2172 m × 0.138 m
(jrl-umi3218/jrl-walkgen, src/data/HRP2Specificities.xml).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from repro.contact.contact import Contact, frame_from_normal
from repro.contact.planar import Contact2D
from repro.errors import InputError

HRP2_SOLE = (0.2172, 0.138)   # [m] length (x), width (y); HRP2Specificities.xml


def rectangle_contacts(centre, yaw: float = 0.0, size=HRP2_SOLE, mu: float = 0.5,
                       normal=(0.0, 0.0, 1.0), beta: float = 1.0, alpha: float = 1.0,
                       name: str = "sole") -> list[Contact]:
    """Four corner contacts of a flat rectangle (a sole) [m], all with the same normal.

    Args:
        centre: (3,) centre of the rectangle [m].
        yaw: rotation of the rectangle about the normal [rad] (0: length along world x).
        size: (length, width) [m].
        mu: friction coefficient.
        normal: the surface normal (world).
        beta: weight β of Eq. 9 of each corner.
        alpha: weight α of Eq. 9 (tangential / normal).
        name: prefix of the corner names (``<name>_fl``, ``_fr``, ``_br``, ``_bl``).
    """
    R = frame_from_normal(normal, tangent_hint=(np.cos(yaw), np.sin(yaw), 0.0)
                          if abs(np.asarray(normal, float)[2]) > 0.5 else None)
    c = np.asarray(centre, dtype=float)
    L, W = size
    out = []
    for sx, sy, tag in ((1, 1, "fl"), (1, -1, "fr"), (-1, -1, "br"), (-1, 1, "bl")):
        p = c + R[:, 0] * sx * L / 2 + R[:, 1] * sy * W / 2
        out.append(Contact(p, R, mu, beta, alpha, f"{name}_{tag}"))
    return out


def stance_from_model(robot, q, names: Sequence[str], mu: float | Mapping[str, float],
                      beta: float | Mapping[str, float] = 1.0,
                      alpha: float | Mapping[str, float] = 1.0,
                      world_normal=None) -> list[Contact]:
    """Contacts of a :class:`repro.models.RobotModel` at configuration ``q``.

    Each contact frame contributes its points (four sole corners, one hand
    point, ...) at their world positions [m].  The normal is the frame's
    nominal normal mapped to the world, or ``world_normal`` for every contact
    (e.g. (0, 0, 1) for a flat floor and a horizontal table: the normal is the
    surface's, whatever the hand's orientation).  ``mu``, ``beta``, ``alpha``
    may be per contact-frame name.
    """
    def get(v, k):
        return float(v[k]) if isinstance(v, Mapping) else float(v)
    out = []
    for nm in names:
        cf = robot.contact(nm)
        M = robot.frame_placement(q, cf.frame)
        n = M.rotation @ cf.normal if world_normal is None else np.asarray(world_normal, float)
        R = frame_from_normal(n)
        for k, p in enumerate(cf.points @ M.rotation.T + M.translation):
            out.append(Contact(p, R, get(mu, nm), get(beta, nm), get(alpha, nm), f"{nm}_{k}"))
    if not out:
        raise InputError("names must list at least one contact frame")
    return out


def planar_stance_from_model(robot, q, names: Sequence[str], mu: float,
                             beta: float | Mapping[str, float] = 1.0,
                             alpha: float | Mapping[str, float] = 1.0,
                             world_normal=(0.0, 1.0)) -> list[Contact2D]:
    """Planar contacts (x, z) of a sagittal model (``hrp2_2d``) at ``q``; normal (x, z)."""
    def get(v, k):
        return float(v[k]) if isinstance(v, Mapping) else float(v)
    out = []
    for nm in names:
        cf = robot.contact(nm)
        M = robot.frame_placement(q, cf.frame)
        for k, p in enumerate(cf.points @ M.rotation.T + M.translation):
            out.append(Contact2D.from_normal([p[0], p[2]], world_normal, mu, get(beta, nm),
                                             get(alpha, nm), f"{nm}_{k}"))
    return out
