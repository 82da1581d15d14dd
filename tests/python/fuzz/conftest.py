"""Profiles of the fuzz targets (Hypothesis) and the worker process they share.

- ``ci`` (the default, what ``make test`` runs): 300 examples per target, derandomized (a
  fixed seed, so CI sees the same inputs every run), no example database.
- ``fuzz`` (``make fuzz``): 20,000 examples per target, random, with the example database in
  ``.hypothesis/`` so a failure found once is replayed first next time.
- ``smoke``: 20 examples per target, for a quick look while editing a strategy.

Select one with ``UVMS_OSC_FUZZ_PROFILE=fuzz`` or Hypothesis's own ``--hypothesis-profile``.
``UVMS_OSC_FUZZ_PROGRESS=FILE`` keeps the count of examples run in FILE (for long runs).
No profile has a wall-clock ``deadline``: on a shared machine it would fail on noise. A hang
is caught instead by the worker's hard timeout (``UVMS_OSC_FUZZ_TIMEOUT`` seconds, default
60), and it is reported, and shrunk, like any other failure.
"""

from __future__ import annotations

import os

import pytest
from fuzz_worker import Worker
from hypothesis import HealthCheck, settings

_COMMON = dict(
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.large_base_example],
    print_blob=True,
)
settings.register_profile("ci", max_examples=300, derandomize=True, database=None, **_COMMON)
settings.register_profile("fuzz", max_examples=20_000, **_COMMON)
settings.register_profile("smoke", max_examples=20, derandomize=True, database=None, **_COMMON)
settings.load_profile(os.environ.get("UVMS_OSC_FUZZ_PROFILE", "ci"))


@pytest.fixture(scope="session")
def worker():
    """The fuzz targets' worker process (``fuzz_worker.Worker``)."""
    w = Worker(
        timeout=float(os.environ.get("UVMS_OSC_FUZZ_TIMEOUT", "60")),
        progress=os.environ.get("UVMS_OSC_FUZZ_PROGRESS"),
    )
    yield w
    w.close()
