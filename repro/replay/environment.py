"""The world of a replay, built from the planned contacts.

The floor and one box per non-floor contact surface (a table top, a wall).

A motion file states, for every contact, world targets and a normal; nothing else of
the scene.  The replay builds the smallest scene those data imply:

* the **floor**: the plane z = 0 (a contact whose normal is +z and whose targets lie
  at z = 0 within 1 µm stands on it);
* each other contact plane (normal n, offset d = n · target; contacts sharing the
  plane within 1 µm and 1e-6 in the normal share one box, e.g. both hands on one
  table) becomes a **slab**: a box whose face with outward normal n is the plane,
  covering the targets' bounding rectangle in that plane grown by
  :data:`SLAB_MARGIN` on every side, and :data:`SLAB_THICKNESS` thick behind it.  A
  table is therefore its top (no legs) and a wall a panel; the rest of the real
  furniture, which the file does not describe, is absent, and any contact with the
  slab outside the planned phases is reported as unplanned.

Units: [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from repro.errors import InputError

#: Margin of a slab around its targets in its plane [m].  The file gives no table size;
#: the smallest surface that holds the contacts is used.  (The committed HRP-2 flexing
#: hands pass 2 cm below the top level 0.1-0.3 m before the targets on their way in: a
#: table extending 0.10 m or more toward the robot, as drawn in the figures, is hit
#: before the planned touch-down; ``plan_clearance`` in the replay table measures it.)
SLAB_MARGIN = 0.03
#: Thickness of a slab behind its contact face [m].
SLAB_THICKNESS = 0.05
#: Tolerances for grouping planes [m] and normals [-].
_PLANE_TOL, _NORMAL_TOL = 1e-6, 1e-6


@dataclass(frozen=True)
class Slab:
    """A box whose face of outward normal ``normal`` holds contact targets.

    Attributes:
        name: ``"slab0"``, ``"slab1"``...
        center: (3,) world centre [m].
        rotation: (3, 3) world orientation; columns (t1, t2, n), n the face normal.
        half_size: (3,) half extents along (t1, t2, n) [m].
        contacts: keys of the planned contacts on its face.
    """

    name: str
    center: np.ndarray
    rotation: np.ndarray
    half_size: np.ndarray
    contacts: tuple[str, ...]

    @property
    def normal(self) -> np.ndarray:
        """Outward normal of the contact face."""
        return self.rotation[:, 2]

    @property
    def face_offset(self) -> float:
        """Offset ``d`` of the contact face ``{x : n · x = d}`` [m]."""
        return float(self.normal @ self.center + self.half_size[2])


@dataclass(frozen=True)
class Environment:
    """Floor (z = 0) and slabs; ``floor_contacts`` are the keys standing on the floor."""

    slabs: tuple[Slab, ...]
    floor_contacts: tuple[str, ...]

    def describe(self) -> str:
        """One line per surface (for logs and results.md)."""
        out = [f"floor z = 0 ({', '.join(self.floor_contacts) or 'no planned contact'})"]
        for s in self.slabs:
            out.append(f"{s.name}: face normal {np.round(s.normal, 6).tolist()} at offset "
                       f"{s.face_offset:.4f} m, half sizes {np.round(s.half_size, 4).tolist()} "
                       f"m ({', '.join(s.contacts)})")
        return "; ".join(out)


def _basis(n: np.ndarray) -> np.ndarray:
    e = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = e - (e @ n) * n
    t1 /= np.linalg.norm(t1)
    return np.column_stack([t1, np.cross(n, t1), n])


def from_contacts(contacts) -> Environment:
    """The :class:`Environment` of planned contacts (module docstring).

    Args:
        contacts: iterable of objects with ``key``, ``targets`` (k, 3) [m] and
            ``normal`` (3,) (e.g. :class:`repro.replay.plan.PlannedContact`).

    Raises:
        InputError: a contact has no targets or a non-unit normal.
    """
    floor: list[str] = []
    planes: list[tuple[np.ndarray, float, list[str], list[np.ndarray]]] = []
    for c in contacts:
        tg = np.atleast_2d(np.asarray(c.targets, dtype=float))
        n = np.asarray(c.normal, dtype=float)
        if tg.size == 0 or abs(np.linalg.norm(n) - 1.0) > 1e-6:
            raise InputError(f"contacts[{c.key!r}]: needs targets and a unit normal")
        d = tg @ n
        if np.ptp(d) > _PLANE_TOL:
            raise InputError(f"contacts[{c.key!r}]: targets not in one plane of normal {n}")
        if np.linalg.norm(n - [0, 0, 1]) < _NORMAL_TOL and abs(d[0]) < _PLANE_TOL:
            floor.append(c.key)
            continue
        for pn, pd, keys, pts in planes:
            if np.linalg.norm(pn - n) < _NORMAL_TOL and abs(pd - d[0]) < _PLANE_TOL:
                keys.append(c.key)
                pts.append(tg)
                break
        else:
            planes.append((n, float(d[0]), [c.key], [tg]))
    slabs = []
    for i, (n, d, keys, pts) in enumerate(planes):
        B = _basis(n)
        P = np.vstack(pts)
        uv = P @ B[:, :2]
        lo, hi = uv.min(axis=0) - SLAB_MARGIN, uv.max(axis=0) + SLAB_MARGIN
        half = np.array([*(0.5 * (hi - lo)), 0.5 * SLAB_THICKNESS])
        centre = B[:, :2] @ (0.5 * (lo + hi)) + (d - 0.5 * SLAB_THICKNESS) * n
        slabs.append(Slab(f"slab{i}", centre, B, half, tuple(keys)))
    return Environment(tuple(slabs), tuple(floor))


__all__ = ["Environment", "SLAB_MARGIN", "SLAB_THICKNESS", "Slab", "from_contacts"]
