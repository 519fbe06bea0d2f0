import os
from pathlib import Path

import pytest

import imuguard
from reference_flight import closed_loop


if os.environ.get("IMUGUARD_MUTATION"):
    # The mutation run (scripts/mutation-python): a failing property test is a killed mutant,
    # so stop at the first failing example instead of shrinking it (shrinking cost ~1 min per
    # mutant), and keep no example database between mutants.
    from hypothesis import Phase, settings

    settings.register_profile("mutation", phases=[Phase.explicit, Phase.generate], database=None, deadline=None)
    settings.load_profile("mutation")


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


#: IMUGUARD_REQUIRE_DATA=1 (CI with the data mounted): a missing log fails the test instead.
REQUIRE_DATA = os.environ.get("IMUGUARD_REQUIRE_DATA", "") not in ("", "0")


_LOGS = {}


def shared_log(rel: str):
    """The shared real flight log ``rel`` read by ``imuguard.logs.read_log``, once per test
    session (skipped or failed like :func:`data_file` when absent)."""
    if rel not in _LOGS:
        from imuguard.logs import read_log

        _LOGS[rel] = read_log(data_file(rel))
    return _LOGS[rel]


def data_file(rel: str) -> Path:
    """A shared real flight log; the test is skipped, saying where it looked, without it (or
    fails, with IMUGUARD_REQUIRE_DATA=1)."""
    p = DATA / rel
    if not p.is_file():
        msg = f"shared real flight data not found at {p}"
        if REQUIRE_DATA:
            pytest.fail(msg + " (IMUGUARD_REQUIRE_DATA is set)", pytrace=False)
        pytest.skip(msg)
    return p
