"""Physical constants and units shared by every layer (SI throughout).

One place for the numbers that were spelled ``G``, ``G0`` or ``9.81`` across the suite.
"""

from __future__ import annotations

#: Standard gravity [m/s²], the magnitude of every model's gravity vector (Pinocchio's
#: default ``model.gravity`` is (0, 0, -9.81); the robot models keep it).
GRAVITY: float = 9.81

#: Scale of the contact-drift rows of the NLP [m] (a row value of 1 is 1 mm).
DRIFT_UNIT: float = 1e-3
#: Scale of the distance (collision) rows of the NLP [m] (a row value of 1 is 1 cm).
DISTANCE_UNIT: float = 1e-2

__all__ = ["DISTANCE_UNIT", "DRIFT_UNIT", "GRAVITY"]
