"""repro.trajectory.tolerances: stated once, validated, and the ones the verification uses."""

from __future__ import annotations

import pytest

from repro.errors import InputError
from repro.trajectory.tolerances import DEFAULTS, FAMILIES, UNITS, Tolerances
from repro.verification import verify


def test_defaults_are_the_verifications_and_every_family_has_a_unit():
    assert verify.TOLERANCES == DEFAULTS.to_dict()
    assert set(DEFAULTS.to_dict()) == set(FAMILIES) == set(UNITS)
    # the position tolerance covers IPOPT's relaxed bounds (1e-8 * max(1, |limit| <= pi))
    assert DEFAULTS.position >= 1e-8 * 3.2


def test_overrides_and_named_errors():
    t = Tolerances.from_dict({"drift": 2e-5, "torque": 1e-2})
    assert t.drift == 2e-5 and t.torque == 1e-2 and t.position == DEFAULTS.position
    assert t.replace(friction=0.5).friction == 0.5
    with pytest.raises(InputError, match=r"^scenario\.tolerances\.torqe: unknown family"):
        Tolerances.from_dict({"torqe": 1.0}, "scenario.tolerances")
    with pytest.raises(InputError, match=r"^tolerances\.drift: must be finite and >= 0"):
        Tolerances.from_dict({"drift": -1.0})
    with pytest.raises(InputError, match=r"^tolerances\.torque: expected a number"):
        Tolerances.from_dict({"torque": "1e-3"})
    with pytest.raises(InputError, match="family: unknown"):
        DEFAULTS["speed"]
