import os
from pathlib import Path

import pytest

import imuguard
from imuguard._flight import closed_loop


@pytest.fixture(scope="session")
def quad():
    return imuguard.VehicleParams.example_125g()


def fly(params, n, amp=0.1):
    """A closed-loop truth flight of ``params`` (see reference.closed_loop), cached."""
    key = (params, n, amp)
    if key not in _FLIGHTS:
        _FLIGHTS[key] = closed_loop(params, n, amp)
    return _FLIGHTS[key]


_FLIGHTS = {}


#: The shared real flight logs (../shared/data beside the repository, or $IMUGUARD_DATA).
DATA = Path(os.environ.get("IMUGUARD_DATA", Path(__file__).resolve().parents[1].parent / "shared" / "data"))


def data_file(rel: str) -> Path:
    """A shared real flight log; the test is skipped, saying where it looked, without it."""
    p = DATA / rel
    if not p.is_file():
        pytest.skip(f"shared real flight data not found at {p}")
    return p
