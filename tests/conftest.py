"""Test-session set-up, shared fixtures, and the guard that keeps `make test-fast` fast.

The session pins the BLAS / OpenMP thread counts as the entry points do
(:func:`repro.results.threads.pin_threads`), so solves in tests are repeatable.

Fixtures (session-scoped where the value is immutable):

* ``hrp2``, ``hrp2_2d``, ``talos``: the robot models (``repro.models.load``; a test
  module that needs something else under one of these names defines its own);
* ``seed``: the default seed of random test data (:data:`SEED`), and ``rng`` a fresh
  ``numpy.random.Generator`` seeded with it for every test.  Tests that need
  specific data keep their own literal seeds: every random thing is seeded.

Markers: ``slow`` (declared in pyproject.toml) marks every test that solves an NLP,
runs an experiment's quick run or takes more than about 3 s; ``make test-fast`` runs
``-m "not slow"``.  A module-scoped fixture that solves makes every test using it
slow: :data:`SLOW_FIXTURES` lists them, and collection fails for a test that uses
one without the marker (it would pull the solve into ``make test-fast``).

Helper modules live in ``tests/helpers/`` and are imported as
``tests.helpers.<name>`` (never by bare name).
"""

from __future__ import annotations

import numpy as np
import pytest

from repro import models
from repro.models import RobotModel
from repro.results.threads import pin_threads

pin_threads()

#: Default seed of random test data (the date of the paper's conference, RSJ 2010).
SEED = 20100907

#: (test module, fixture) pairs whose setup solves an NLP or runs an experiment.
SLOW_FIXTURES = {
    ("tests/app/test_checks.py", "outputs"),            # quick runs of the experiments
    ("tests/motion/test_motion.py", "solved"),          # a 2D IPOPT solve
    ("tests/motion/test_motion_forces.py", "study"),    # forces-2d quick run
    ("tests/studies/test_flexing.py", "quick_run"),     # the 3D flexing quick run
    ("tests/studies/test_taylor_vs_grid.py", "tvg"),    # taylor-vs-grid quick run
    ("tests/app/test_export.py", "planar"),             # 1 kHz samples of a 2D file
    ("tests/app/test_export.py", "spatial"),            # 1 kHz samples of a 3D file
    ("tests/studies/test_other_robots.py", "quick_run"),  # other-robots quick run
}


@pytest.fixture(scope="session")
def hrp2() -> RobotModel:
    """The HRP-2 reconstruction (3D, free-flyer base)."""
    return models.load("hrp2")


@pytest.fixture(scope="session")
def hrp2_2d() -> RobotModel:
    """The planar (sagittal) HRP-2."""
    return models.load("hrp2_2d")


@pytest.fixture(scope="session")
def talos() -> RobotModel:
    """Talos from example-robot-data."""
    return models.load("talos")


@pytest.fixture(scope="session")
def seed() -> int:
    """The default seed of random test data."""
    return SEED


@pytest.fixture
def rng(seed: int) -> np.random.Generator:
    """A generator seeded with :data:`SEED`, fresh for every test."""
    return np.random.default_rng(seed)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Refuse a test that uses a fixture of :data:`SLOW_FIXTURES` without ``@pytest.mark.slow``."""
    root = config.rootpath
    bad = []
    for item in items:
        path = item.path.relative_to(root).as_posix() if item.path.is_relative_to(root) else ""
        used = {name for mod, name in SLOW_FIXTURES if mod == path} & set(item.fixturenames)
        if used and item.get_closest_marker("slow") is None:
            bad.append(f"{item.nodeid} (uses {', '.join(sorted(used))})")
    if bad:
        raise pytest.UsageError("tests using a slow fixture must be marked @pytest.mark.slow:\n  "
                                + "\n  ".join(bad))
